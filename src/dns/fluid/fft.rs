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
    /// Per-thread plane buffers (see [`PlaneScratch`]).
    pool: PlaneScratch,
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
            pool: PlaneScratch::new((GROUP + 1) * n * nc),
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
        assert_eq!(input.len(), self.n.pow(3), "Fft3::forward: input length");
        self.forward_xy(input);
        self.z_pass(true, |fwd, _, slab, scratch, _| {
            fwd.process_with_scratch(slab, scratch);
        });
    }

    /// Inverse transform of [`Fft3::spectrum`] into the real `output` (length n^3), normalised
    /// by 1/n^3 so that `inverse(forward(f)) = f`. The spectrum is used as scratch (destroyed).
    pub fn inverse(&mut self, output: &mut [f64]) {
        assert_eq!(output.len(), self.n.pow(3), "Fft3::inverse: output length");
        self.z_pass(false, |_, inv, slab, scratch, _| {
            inv.process_with_scratch(slab, scratch);
        });
        self.inverse_xy(output);
    }

    /// `inverse(symbol * forward(input))` in one sweep: the spectrum is multiplied by the real
    /// `symbol` (one value per stored mode, in the layout of [`Fft3::spectrum`]) between the
    /// forward and the inverse z transforms of each slab, while the slab is in cache. The
    /// result is bit for bit that of [`Fft3::forward`], a multiplication and [`Fft3::inverse`].
    pub fn filter(&mut self, input: &[f64], symbol: &[f64], output: &mut [f64]) {
        let n3 = self.n.pow(3);
        assert_eq!(input.len(), n3, "Fft3::filter: input length");
        assert_eq!(output.len(), n3, "Fft3::filter: output length");
        assert_eq!(symbol.len(), self.spec.len(), "Fft3::filter: symbol length");
        self.forward_xy(input);
        self.z_pass(true, |fwd, inv, slab, scratch, off| {
            fwd.process_with_scratch(slab, scratch);
            let len = slab.len();
            for (z, l) in slab.iter_mut().zip(&symbol[off..off + len]) {
                *z *= *l;
            }
            inv.process_with_scratch(slab, scratch);
        });
        self.inverse_xy(output);
    }

    /// x (real) and y transforms, plane by plane, into `tmp` (layout `j + n (mx + nc k)`).
    fn forward_xy(&mut self, input: &[f64]) {
        let (n, nc) = (self.n, self.nc);
        let pl = n * nc;
        let sl = self.scratch_len;
        let (r2c, fwd) = (&self.r2c, &self.fwd);
        let pool = &self.pool;
        self.tmp
            .par_chunks_mut(pl)
            .zip(self.scratch.par_chunks_mut(sl))
            .zip(self.rline.par_chunks_mut(n))
            .zip(input.par_chunks(n * n))
            .for_each(|(((tmp, scratch), rline), plane)| {
                let mut buf = pool.get();
                let work = &mut buf[..pl];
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
    }

    /// The z pass on the spectrum: with `gather` (right after [`Fft3::forward_xy`]) the
    /// global transpose tmp[k][mx][my] -> spec[my][mx][k] first; then `f(fwd, inv, slab, scratch, offset)` on
    /// each slab of fixed my (contiguous z lines; `offset` is the slab's index in the
    /// spectrum). Slabs go in groups of [`GROUP`] consecutive my so that each cache line of
    /// `tmp` read by the transpose is used whole.
    fn z_pass<F>(&mut self, gather: bool, f: F)
    where
        F: Fn(&dyn Fft<f64>, &dyn Fft<f64>, &mut [Complex64], &mut [Complex64], usize) + Sync,
    {
        let (n, nc) = (self.n, self.nc);
        let pl = n * nc;
        let sl = self.scratch_len;
        let (fwd, inv) = (&*self.fwd, &*self.inv);
        let scr = fwd
            .get_inplace_scratch_len()
            .max(inv.get_inplace_scratch_len());
        let tmp = &self.tmp;
        self.spec
            .par_chunks_mut(pl * GROUP)
            .zip(self.scratch.par_chunks_mut(sl * GROUP))
            .enumerate()
            .for_each(|(g, (slabs, scratch))| {
                let my0 = g * GROUP;
                let cnt = slabs.len() / pl;
                if gather {
                    for mx in 0..nc {
                        for k in 0..n {
                            let src = &tmp[my0 + n * (mx + nc * k)..][..cnt];
                            for (t, v) in src.iter().enumerate() {
                                slabs[t * pl + mx * n + k] = *v;
                            }
                        }
                    }
                }
                for (t, slab) in slabs.chunks_mut(pl).enumerate() {
                    f(fwd, inv, slab, &mut scratch[..scr], (my0 + t) * pl);
                }
            });
    }

    /// Inverse y and x (real) transforms of the spectrum after its inverse z pass, normalised
    /// by 1/n^3, into `output`. Planes of fixed k go in groups of [`GROUP`] so that the
    /// gather from the z-fastest spectrum uses whole cache lines.
    fn inverse_xy(&mut self, output: &mut [f64]) {
        let (n, nc) = (self.n, self.nc);
        let pl = n * nc;
        let sl = self.scratch_len;
        let (c2r, inv) = (&self.c2r, &self.inv);
        let spec = &self.spec;
        let norm = 1.0 / (n * n * n) as f64;
        let even = n % 2 == 0;
        let pool = &self.pool;
        self.scratch
            .par_chunks_mut(sl * GROUP)
            .zip(output.par_chunks_mut(n * n * GROUP))
            .enumerate()
            .for_each(|(g, (scratch, planes))| {
                let k0 = g * GROUP;
                let cnt = planes.len() / (n * n);
                let mut buf = pool.get();
                let (tmps, work) = buf.split_at_mut(pl * GROUP);
                let (tmps, work) = (&mut tmps[..pl * cnt], &mut work[..pl]);
                for mx in 0..nc {
                    for my in 0..n {
                        let src = &spec[k0 + n * (mx + nc * my)..][..cnt];
                        for (t, v) in src.iter().enumerate() {
                            tmps[t * pl + mx * n + my] = *v;
                        }
                    }
                }
                for (tmp, plane) in tmps.chunks_mut(pl).zip(planes.chunks_mut(n * n)) {
                    inv.process_with_scratch(tmp, &mut scratch[..inv.get_inplace_scratch_len()]);
                    transpose(tmp, work, nc, n);
                    for j in 0..n {
                        let line = &mut work[j * nc..(j + 1) * nc];
                        // c2r needs exactly real k = 0 and Nyquist bins (they are, up to
                        // round-off).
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
                }
            });
    }
}

/// Plane-sized work buffers, one per worker thread, for the steps that never leave a plane
/// (x transform and local transpose, inverse y transform and transpose): kept in the cache
/// instead of a field-sized buffer that would be streamed through memory twice. Their content
/// never outlives one plane, so which thread uses which buffer does not change the result.
struct PlaneScratch {
    len: usize,
    bufs: std::sync::RwLock<Vec<std::sync::Mutex<Vec<Complex64>>>>,
}

impl PlaneScratch {
    fn new(len: usize) -> Self {
        PlaneScratch {
            len,
            bufs: std::sync::RwLock::new(Vec::new()),
        }
    }

    /// The calling worker's buffer (made on first use).
    fn get(&self) -> PlaneGuard<'_> {
        let t = rayon::current_thread_index().unwrap_or(0);
        loop {
            {
                let bufs = self.bufs.read().unwrap_or_else(|e| e.into_inner());
                if let Some(m) = bufs.get(t) {
                    // A worker runs one plane at a time, so the buffer is free; a poisoned
                    // lock only held scratch.
                    let mut v = std::mem::take(&mut *m.lock().unwrap_or_else(|e| e.into_inner()));
                    drop(bufs);
                    if v.len() < self.len {
                        // Taken by another caller outside the pool (index 0): a fresh one.
                        v = vec![Complex64::new(0.0, 0.0); self.len];
                    }
                    return PlaneGuard { owner: self, t, v };
                }
            }
            let mut bufs = self.bufs.write().unwrap_or_else(|e| e.into_inner());
            while bufs.len() <= t {
                bufs.push(std::sync::Mutex::new(vec![
                    Complex64::new(0.0, 0.0);
                    self.len
                ]));
            }
        }
    }
}

/// A worker's plane buffer, handed back on drop.
struct PlaneGuard<'a> {
    owner: &'a PlaneScratch,
    t: usize,
    v: Vec<Complex64>,
}

impl std::ops::Deref for PlaneGuard<'_> {
    type Target = [Complex64];
    fn deref(&self) -> &[Complex64] {
        &self.v
    }
}

impl std::ops::DerefMut for PlaneGuard<'_> {
    fn deref_mut(&mut self) -> &mut [Complex64] {
        &mut self.v
    }
}

impl Drop for PlaneGuard<'_> {
    fn drop(&mut self) {
        let bufs = self.owner.bufs.read().unwrap_or_else(|e| e.into_inner());
        let mut g = bufs[self.t].lock().unwrap_or_else(|e| e.into_inner());
        *g = std::mem::take(&mut self.v);
    }
}

/// Slabs (or planes) handled together by the global transposes: 4 complex values = one
/// 64-byte cache line.
const GROUP: usize = 4;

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
    fn filter_equals_forward_multiply_inverse_bit_for_bit() {
        // n = 10: the groups of 4 slabs end with a partial group of 2.
        for n in [10usize, 8, 7] {
            let f = field(n);
            let mut fft = Fft3::new(n);
            let symbol: Vec<f64> = (0..fft.spectral_len())
                .map(|s| {
                    let (a, b, c) = fft.mode(s);
                    1.0 / (1.0 + (a * a + 2 * b * b + 3 * c * c) as f64)
                })
                .collect();
            fft.forward(&f);
            for (z, l) in fft.spectrum_mut().iter_mut().zip(&symbol) {
                *z *= *l;
            }
            let mut reference = vec![0.0; f.len()];
            fft.inverse(&mut reference);
            let mut filtered = vec![0.0; f.len()];
            fft.filter(&f, &symbol, &mut filtered);
            assert_eq!(filtered, reference, "n {n}");
            // And it is a filter: the mean mode (symbol 1) is kept.
            let mean = |a: &[f64]| a.iter().sum::<f64>() / a.len() as f64;
            assert!((mean(&filtered) - mean(&f)).abs() < 1e-12, "n {n}");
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
