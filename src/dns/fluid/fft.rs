//! A reusable 3-D real-to-complex FFT on an n^3 periodic array (x fastest), built from
//! realfft along x and rustfft along y and z, parallel over planes with rayon.
//!
//! Plan once with [`Fft3::new`], then [`Fft3::forward`] fills the half spectrum held inside
//! the type and [`Fft3::inverse`] turns it back into a real field (normalised: inverse of
//! forward is the identity). Nothing is allocated after `new`. Every line transform is done
//! in a fixed order inside its plane, so results do not depend on the number of threads.
//!
//! Spectral layout: mode (mx, my, mz) with mx in 0..=n/2 (the real-FFT half) and my, mz in
//! 0..n (FFT order: index m means wavenumber m for m <= n/2, m - n above) is stored at
//! `s = mz + n (mx + nc my)` with nc = n/2 + 1, i.e. z fastest. [`Fft3::mode`] gives the signed
//! integer wavenumbers of an index and [`Fft3::weight`] its multiplicity in Parseval sums.

use rayon::prelude::*;
use realfft::num_complex::Complex64;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// A planned 3-D real FFT of side `n` with its own spectrum and scratch.
pub struct Fft3 {
    n: usize,
    nc: usize,
    r2c: Arc<dyn RealToComplex<f64>>,
    c2r: Arc<dyn ComplexToReal<f64>>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    /// The half spectrum, layout `mz + n (mx + nc my)`.
    spec: Vec<Complex64>,
    /// Plane work buffer, layout `mx + nc (j + n k)`.
    work: Vec<Complex64>,
    /// Transposed planes, layout `j + n (mx + nc k)`.
    tmp: Vec<Complex64>,
    /// Per-plane scratch of rustfft and realfft.
    scratch: Vec<Complex64>,
    scratch_len: usize,
    /// Per-plane real line buffers.
    rline: Vec<f64>,
}

impl std::fmt::Debug for Fft3 {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Fft3").field("n", &self.n).finish()
    }
}

impl Fft3 {
    /// Plans the transforms of an `n`^3 array (any n >= 2; powers of two and small primes are fastest).
    pub fn new(n: usize) -> Self {
        assert!(n >= 2, "Fft3 needs n >= 2, got {n}");
        let nc = n / 2 + 1;
        let mut rp = RealFftPlanner::<f64>::new();
        let r2c = rp.plan_fft_forward(n);
        let c2r = rp.plan_fft_inverse(n);
        let mut cp = FftPlanner::<f64>::new();
        let fwd = cp.plan_fft_forward(n);
        let inv = cp.plan_fft_inverse(n);
        let scratch_len = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len())
            .max(r2c.get_scratch_len())
            .max(c2r.get_scratch_len())
            .max(1);
        let len = n * n * nc;
        let zero = Complex64::new(0.0, 0.0);
        Fft3 {
            n,
            nc,
            r2c,
            c2r,
            fwd,
            inv,
            spec: vec![zero; len],
            work: vec![zero; len],
            tmp: vec![zero; len],
            scratch: vec![zero; scratch_len * n],
            scratch_len,
            rline: vec![0.0; n * n],
        }
    }

    /// Side of the array.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Number of stored modes n^2 (n/2 + 1).
    pub fn spectral_len(&self) -> usize {
        self.spec.len()
    }

    /// The half spectrum after [`Fft3::forward`] (unnormalised: the k = 0 mode is the sum).
    pub fn spectrum(&self) -> &[Complex64] {
        &self.spec
    }

    /// The half spectrum, to be modified before [`Fft3::inverse`].
    pub fn spectrum_mut(&mut self) -> &mut [Complex64] {
        &mut self.spec
    }

    /// Signed integer wavenumbers (mx, my, mz) of spectral index `s` (mx >= 0); the physical
    /// wavenumber is 2 pi m / L.
    #[inline]
    pub fn mode(&self, s: usize) -> (i64, i64, i64) {
        let n = self.n;
        let mz = s % n;
        let rest = s / n;
        let mx = rest % self.nc;
        let my = rest / self.nc;
        let signed = |m: usize| {
            if m <= n / 2 {
                m as i64
            } else {
                m as i64 - n as i64
            }
        };
        (mx as i64, signed(my), signed(mz))
    }

    /// Multiplicity of spectral index `s` in a sum over the full spectrum: 1 for mx = 0 and
    /// (n even) mx = n/2, else 2 (the conjugate mode is not stored).
    #[inline]
    pub fn weight(&self, s: usize) -> f64 {
        let mx = (s / self.n) % self.nc;
        if mx == 0 || (self.n % 2 == 0 && mx == self.n / 2) {
            1.0
        } else {
            2.0
        }
    }

    /// Forward transform of the real `input` (length n^3, x fastest) into [`Fft3::spectrum`]:
    /// F(m) = sum_x f(x) exp(-2 pi i m.x / n).
    pub fn forward(&mut self, input: &[f64]) {
        let (n, nc) = (self.n, self.nc);
        assert_eq!(input.len(), n * n * n, "Fft3::forward: input length");
        let pl = n * nc;
        let sl = self.scratch_len;
        let (r2c, fwd) = (&self.r2c, &self.fwd);
        // x (real) then y, plane by plane.
        self.work
            .par_chunks_mut(pl)
            .zip(self.tmp.par_chunks_mut(pl))
            .zip(self.scratch.par_chunks_mut(sl))
            .zip(self.rline.par_chunks_mut(n))
            .zip(input.par_chunks(n * n))
            .for_each(|((((work, tmp), scratch), rline), plane)| {
                for j in 0..n {
                    rline.copy_from_slice(&plane[j * n..(j + 1) * n]);
                    r2c.process_with_scratch(
                        rline,
                        &mut work[j * nc..(j + 1) * nc],
                        &mut scratch[..r2c.get_scratch_len()],
                    )
                    .expect("realfft forward: buffer sizes are fixed at planning");
                }
                transpose(work, tmp, n, nc);
                fwd.process_with_scratch(tmp, &mut scratch[..fwd.get_inplace_scratch_len()]);
            });
        // Global transpose tmp[k][mx][my] -> spec[my][mx][k], then z.
        let tmp = &self.tmp;
        self.spec
            .par_chunks_mut(pl)
            .zip(self.scratch.par_chunks_mut(sl))
            .enumerate()
            .for_each(|(my, (slab, scratch))| {
                for mx in 0..nc {
                    let row = &mut slab[mx * n..(mx + 1) * n];
                    for (k, r) in row.iter_mut().enumerate() {
                        *r = tmp[my + n * (mx + nc * k)];
                    }
                }
                fwd.process_with_scratch(slab, &mut scratch[..fwd.get_inplace_scratch_len()]);
            });
    }

    /// Inverse transform of [`Fft3::spectrum`] into the real `output` (length n^3), normalised
    /// by 1/n^3 so that `inverse(forward(f)) = f`. The spectrum is used as scratch (destroyed).
    pub fn inverse(&mut self, output: &mut [f64]) {
        let (n, nc) = (self.n, self.nc);
        assert_eq!(output.len(), n * n * n, "Fft3::inverse: output length");
        let pl = n * nc;
        let sl = self.scratch_len;
        let (c2r, inv) = (&self.c2r, &self.inv);
        self.spec
            .par_chunks_mut(pl)
            .zip(self.scratch.par_chunks_mut(sl))
            .for_each(|(slab, scratch)| {
                inv.process_with_scratch(slab, &mut scratch[..inv.get_inplace_scratch_len()]);
            });
        let spec = &self.spec;
        let norm = 1.0 / (n * n * n) as f64;
        let even = n % 2 == 0;
        self.tmp
            .par_chunks_mut(pl)
            .zip(self.work.par_chunks_mut(pl))
            .zip(self.scratch.par_chunks_mut(sl))
            .zip(output.par_chunks_mut(n * n))
            .enumerate()
            .for_each(|(k, (((tmp, work), scratch), plane))| {
                for mx in 0..nc {
                    let row = &mut tmp[mx * n..(mx + 1) * n];
                    for (my, r) in row.iter_mut().enumerate() {
                        *r = spec[k + n * (mx + nc * my)];
                    }
                }
                inv.process_with_scratch(tmp, &mut scratch[..inv.get_inplace_scratch_len()]);
                transpose(tmp, work, nc, n);
                for j in 0..n {
                    let line = &mut work[j * nc..(j + 1) * nc];
                    // c2r needs exactly real k = 0 and Nyquist bins (they are, up to round-off).
                    line[0].im = 0.0;
                    if even {
                        line[nc - 1].im = 0.0;
                    }
                    let out = &mut plane[j * n..(j + 1) * n];
                    c2r.process_with_scratch(line, out, &mut scratch[..c2r.get_scratch_len()])
                        .expect("realfft inverse: buffer sizes are fixed at planning");
                    for o in out.iter_mut() {
                        *o *= norm;
                    }
                }
            });
    }
}

/// Transposes a `rows` x `cols` row-major block `a` into the `cols` x `rows` block `b`.
fn transpose(a: &[Complex64], b: &mut [Complex64], rows: usize, cols: usize) {
    const T: usize = 16;
    for r0 in (0..rows).step_by(T) {
        for c0 in (0..cols).step_by(T) {
            for r in r0..(r0 + T).min(rows) {
                for c in c0..(c0 + T).min(cols) {
                    b[r + rows * c] = a[c + cols * r];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field(n: usize) -> Vec<f64> {
        (0..n * n * n)
            .map(|s| ((s * 7919) % 1000) as f64 / 1000.0 - 0.5 + (s as f64 * 0.37).sin())
            .collect()
    }

    /// Naive O(n^6) DFT of one mode.
    fn naive(f: &[f64], n: usize, m: (i64, i64, i64)) -> Complex64 {
        let mut acc = Complex64::new(0.0, 0.0);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let ph = -2.0
                        * std::f64::consts::PI
                        * ((m.0 * i as i64 + m.1 * j as i64 + m.2 * k as i64) as f64)
                        / n as f64;
                    acc += f[i + n * (j + n * k)] * Complex64::from_polar(1.0, ph);
                }
            }
        }
        acc
    }

    #[test]
    fn forward_matches_naive_dft_even_and_odd() {
        for n in [6usize, 5] {
            let f = field(n);
            let mut fft = Fft3::new(n);
            fft.forward(&f);
            for s in 0..fft.spectral_len() {
                let m = fft.mode(s);
                let d = naive(&f, n, m);
                let e = (fft.spectrum()[s] - d).norm();
                assert!(e < 1e-10, "n {n} mode {m:?}: {} vs {d}", fft.spectrum()[s]);
            }
        }
    }

    #[test]
    fn inverse_of_forward_is_identity_and_parseval_holds() {
        for n in [8usize, 12, 7] {
            let f = field(n);
            let mut fft = Fft3::new(n);
            fft.forward(&f);
            let n3 = (n * n * n) as f64;
            let e_spec: f64 = (0..fft.spectral_len())
                .map(|s| fft.weight(s) * fft.spectrum()[s].norm_sqr())
                .sum::<f64>()
                / n3;
            let e_phys: f64 = f.iter().map(|x| x * x).sum();
            assert!(
                (e_spec - e_phys).abs() < 1e-10 * e_phys,
                "{e_spec} {e_phys}"
            );
            let mut g = vec![0.0; f.len()];
            fft.inverse(&mut g);
            let err = f
                .iter()
                .zip(&g)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(err < 1e-13, "n {n}: {err}");
        }
    }

    #[test]
    fn same_result_on_one_and_two_threads() {
        let n = 16;
        let f = field(n);
        let run = |t| {
            crate::util::threads::with_threads(t, || {
                let mut fft = Fft3::new(n);
                fft.forward(&f);
                fft.spectrum().to_vec()
            })
        };
        assert_eq!(run(1), run(2));
    }
}
