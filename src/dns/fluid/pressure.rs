//! The pressure Poisson equation of the projection step, solved exactly by FFT.
//!
//! The discrete operator is div(grad p) of the MAC grid (the compact 7-point Laplacian), whose
//! Fourier symbol is lambda(m) = -(4/dx^2) sum_d sin^2(pi m_d / n). Dividing by it (and setting
//! the mean of p to zero) inverts the operator exactly, so the projected field satisfies the
//! discrete constraint div(alpha u) + d alpha/dt = 0 to round-off.

use super::fft::Fft3;
use rayon::prelude::*;

/// FFT Poisson solver for lap_h p = f on the periodic n^3 grid.
pub struct Poisson {
    fft: Fft3,
    /// 1/lambda for every stored mode (0 for the mean mode).
    inv_symbol: Vec<f64>,
}

impl std::fmt::Debug for Poisson {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Poisson").field("n", &self.fft.n()).finish()
    }
}

impl Poisson {
    /// Plans the solver of side `n` and cell size `dx`.
    pub fn new(n: usize, dx: f64) -> Self {
        let fft = Fft3::new(n);
        let s2 = |m: i64| {
            let x = (std::f64::consts::PI * m as f64 / n as f64).sin();
            x * x
        };
        let inv_symbol = (0..fft.spectral_len())
            .map(|s| {
                let (a, b, c) = fft.mode(s);
                let lam = -4.0 / (dx * dx) * (s2(a) + s2(b) + s2(c));
                if a == 0 && b == 0 && c == 0 {
                    0.0
                } else {
                    1.0 / lam
                }
            })
            .collect();
        Poisson { fft, inv_symbol }
    }

    /// Solves lap_h p = `rhs` (whose mean is ignored), writing the zero-mean solution into `p`.
    pub fn solve(&mut self, rhs: &[f64], p: &mut [f64]) {
        // Forward, division by the symbol and inverse in one sweep over the spectrum.
        self.fft.filter(rhs, &self.inv_symbol, p);
    }

    /// The transform inside, reused between solves (e.g. for spectra).
    pub fn fft_mut(&mut self) -> &mut Fft3 {
        &mut self.fft
    }
}

/// Subtracts `coef` times the face gradient of the cell field `p` from the face fields `q`:
/// q_x[i] -= coef (p[i] - p[i-1]) / dx, and likewise in y and z.
pub(crate) fn subtract_gradient(
    n: usize,
    dx: f64,
    coef: f64,
    wrap: &super::grid::Wrap,
    p: &[f64],
    q: [&mut [f64]; 3],
) {
    let pl = n * n;
    let c = coef / dx;
    let [qx, qy, qz] = q;
    qx.par_chunks_mut(pl)
        .zip(qy.par_chunks_mut(pl))
        .zip(qz.par_chunks_mut(pl))
        .enumerate()
        .for_each(|(k, ((px, py), pz))| {
            subtract_gradient_plane(n, c, wrap, p, k, [px, py, pz]);
        });
}

/// Plane k of [`subtract_gradient`] with `c` = coef/dx: `q` holds the three face planes.
pub(crate) fn subtract_gradient_plane(
    n: usize,
    c: f64,
    wrap: &super::grid::Wrap,
    p: &[f64],
    k: usize,
    q: [&mut [f64]; 3],
) {
    let [px, py, pz] = q;
    let km = wrap.minus[k];
    for j in 0..n {
        let jm = wrap.minus[j];
        let o = n * (j + n * k);
        let p0 = &p[o..o + n];
        let oy = n * (jm + n * k);
        let py0 = &p[oy..oy + n];
        let oz = n * (j + n * km);
        let pz0 = &p[oz..oz + n];
        let (rx, ry, rz) = (
            &mut px[j * n..(j + 1) * n],
            &mut py[j * n..(j + 1) * n],
            &mut pz[j * n..(j + 1) * n],
        );
        rx[0] -= c * (p0[0] - p0[n - 1]);
        for i in 1..n {
            rx[i] -= c * (p0[i] - p0[i - 1]);
        }
        for i in 0..n {
            ry[i] -= c * (p0[i] - py0[i]);
            rz[i] -= c * (p0[i] - pz0[i]);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::dns::fluid::grid::Wrap;
    use crate::dns::fluid::momentum::divergence;
    use crate::dns::fluid::momentum::tests::noise;

    #[test]
    fn fft_solve_matches_direct_7_point_laplacian() {
        for n in [6usize, 5] {
            let dx = 0.3;
            let c = n * n * n;
            let mut f = noise(c, 9);
            let mean = f.iter().sum::<f64>() / c as f64;
            f.iter_mut().for_each(|x| *x -= mean);
            let mut p = vec![0.0; c];
            let mut ps = Poisson::new(n, dx);
            ps.solve(&f, &mut p);
            // Apply the 7-point Laplacian directly and compare.
            let w = Wrap::new(n);
            let at = |i: usize, j: usize, k: usize| p[i + n * (j + n * k)];
            for k in 0..n {
                for j in 0..n {
                    for i in 0..n {
                        let lap = (at(w.plus[i], j, k)
                            + at(w.minus[i], j, k)
                            + at(i, w.plus[j], k)
                            + at(i, w.minus[j], k)
                            + at(i, j, w.plus[k])
                            + at(i, j, w.minus[k])
                            - 6.0 * at(i, j, k))
                            / (dx * dx);
                        let s = i + n * (j + n * k);
                        assert!(
                            (lap - f[s]).abs() < 1e-11,
                            "n {n} cell {s}: {lap} vs {}",
                            f[s]
                        );
                    }
                }
            }
            assert!(p.iter().sum::<f64>().abs() < 1e-10);
        }
    }

    #[test]
    fn projection_makes_field_discretely_solenoidal() {
        let n = 8;
        let dx = 0.01;
        let c = n * n * n;
        let w = Wrap::new(n);
        let mut q = [noise(c, 1), noise(c, 2), noise(c, 3)];
        let mut d = vec![0.0; c];
        divergence(n, dx, &w, [&q[0], &q[1], &q[2]], &mut d);
        let mut p = vec![0.0; c];
        Poisson::new(n, dx).solve(&d, &mut p);
        {
            let [a, b, e] = &mut q;
            subtract_gradient(n, dx, 1.0, &w, &p, [a, b, e]);
        }
        divergence(n, dx, &w, [&q[0], &q[1], &q[2]], &mut d);
        let m = d.iter().fold(0.0f64, |a, x| a.max(x.abs()));
        assert!(m < 1e-11 / dx, "max div {m}");
    }
}
