//! The filtering kernel G of (2.17)-(2.18): the second step of the two-step projection.
//!
//! The paper (after Capecelatro & Desjardins 2013) diffuses the trilinearly extrapolated field
//! implicitly with a second-order ADI scheme so that the result resembles a Gaussian of
//! characteristic size delta_f. On the periodic box this crate instead applies the *exact* solution
//! of that diffusion problem with the mesh's own second-order Laplacian, in Fourier space:
//!
//! ```text
//! phi_hat(k) <- phi_hat(k) * prod_d exp(-(sigma^2 / 2) * kt_d^2),  kt_d^2 = (2/dx^2)(1 - cos(k_d dx))
//! ```
//!
//! i.e. diffusion to "time" sigma^2/2 with unit diffusivity (the same coefficient NGA2 uses,
//! `0.5 (delta_f / (2 sqrt(2 ln 2)))^2`). This is the lattice Gaussian: its kernel is positive
//! (exp of the discrete Laplacian, which has non-negative off-diagonal entries), its k = 0 gain is
//! exactly 1 so the mesh sum is preserved to round-off, and its variance per direction is exactly
//! sigma^2 on any mesh (even when sigma < dx), which the tests measure.
//!
//! Width convention: delta_f is the full width at half maximum (FWHM), as in NGA2, so
//! `sigma = delta_f / (2 sqrt(2 ln 2)) = delta_f / 2.3548`.
//!
//! The kernel is separable, so it is applied as three passes of 1-D complex FFTs along x, y and
//! z lanes (rustfft), each lane independent: parallel with rayon and independent of the thread count.

use rayon::prelude::*;
use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};
use std::sync::Arc;

/// The Gaussian standard deviation of a kernel whose full width at half maximum is `fwhm`.
pub fn sigma_from_fwhm(fwhm: f64) -> f64 {
    fwhm / (2.0 * (2.0 * std::f64::consts::LN_2).sqrt())
}

/// Spectral lattice-Gaussian filter on a periodic `n`^3 grid (see the module docs).
pub struct GaussianFilter {
    n: usize,
    sigma: f64,
    gain: Vec<f64>,
    fwd: Arc<dyn Fft<f64>>,
    inv: Arc<dyn Fft<f64>>,
    transposed: Vec<f64>,
}

impl std::fmt::Debug for GaussianFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GaussianFilter")
            .field("n", &self.n)
            .field("sigma", &self.sigma)
            .finish()
    }
}

impl GaussianFilter {
    /// A filter of full width at half maximum `fwhm` (m) on an `n`^3 grid of spacing `dx` (m).
    pub fn new(n: usize, dx: f64, fwhm: f64) -> Self {
        let sigma = sigma_from_fwhm(fwhm);
        let gain = (0..n)
            .map(|m| {
                let kdx = 2.0 * std::f64::consts::PI * m as f64 / n as f64;
                let kt2 = 2.0 * (1.0 - kdx.cos()) / (dx * dx);
                (-(sigma * sigma / 2.0) * kt2).exp()
            })
            .collect();
        let mut planner = FftPlanner::new();
        GaussianFilter {
            n,
            sigma,
            gain,
            fwd: planner.plan_fft_forward(n),
            inv: planner.plan_fft_inverse(n),
            transposed: vec![0.0; n * n * n],
        }
    }

    /// The Gaussian standard deviation sigma (m).
    pub fn sigma(&self) -> f64 {
        self.sigma
    }

    fn filter_lanes(&self, data: &mut [f64]) {
        let n = self.n;
        let gain = &self.gain;
        let scale = 1.0 / n as f64;
        data.par_chunks_mut(n * n).for_each(|plane| {
            let mut buf = vec![Complex64::new(0.0, 0.0); n];
            let mut scratch =
                vec![Complex64::new(0.0, 0.0); self.fwd.get_inplace_scratch_len().max(self.inv.get_inplace_scratch_len())];
            for lane in plane.chunks_mut(n) {
                for (b, &x) in buf.iter_mut().zip(lane.iter()) {
                    *b = Complex64::new(x, 0.0);
                }
                self.fwd.process_with_scratch(&mut buf, &mut scratch);
                for (b, g) in buf.iter_mut().zip(gain) {
                    *b *= *g;
                }
                self.inv.process_with_scratch(&mut buf, &mut scratch);
                for (x, b) in lane.iter_mut().zip(&buf) {
                    *x = b.re * scale;
                }
            }
        });
    }

    /// Filters `field` (an `n`^3 array in `i + n (j + n k)` order) in place.
    pub fn apply(&mut self, field: &mut [f64]) {
        let n = self.n;
        assert_eq!(field.len(), n * n * n, "filter: field of the wrong size");
        // x lanes are contiguous.
        self.filter_lanes(field);
        // y lanes: transpose (i, j, k) -> (j, i, k) within planes.
        let mut t = std::mem::take(&mut self.transposed);
        transpose(field, &mut t, n, Axis::Y);
        self.filter_lanes(&mut t);
        transpose(&t, field, n, Axis::Y);
        // z lanes: (i, j, k) -> (k, i, j).
        transpose(field, &mut t, n, Axis::Z);
        self.filter_lanes(&mut t);
        transpose_back_z(&t, field, n);
        self.transposed = t;
    }
}

#[derive(Clone, Copy)]
enum Axis {
    Y,
    Z,
}

/// Copies `src` into `dst` with the chosen axis made the fastest one.
fn transpose(src: &[f64], dst: &mut [f64], n: usize, axis: Axis) {
    match axis {
        Axis::Y => dst.par_chunks_mut(n * n).enumerate().for_each(|(k, plane)| {
            for i in 0..n {
                for j in 0..n {
                    plane[j + n * i] = src[i + n * (j + n * k)];
                }
            }
        }),
        // dst[k + n (i + n j)] = src[i + n (j + n k)]
        Axis::Z => dst.par_chunks_mut(n * n).enumerate().for_each(|(j, plane)| {
            for i in 0..n {
                for k in 0..n {
                    plane[k + n * i] = src[i + n * (j + n * k)];
                }
            }
        }),
    }
}

fn transpose_back_z(src: &[f64], dst: &mut [f64], n: usize) {
    dst.par_chunks_mut(n * n).enumerate().for_each(|(k, plane)| {
        for j in 0..n {
            for i in 0..n {
                plane[i + n * j] = src[k + n * (i + n * j)];
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// Measured variance along each axis of the filtered unit impulse at cell (c, c, c).
    fn impulse_moments(n: usize, dx: f64, fwhm: f64) -> (Vec<f64>, [f64; 3], f64) {
        let c = n / 2;
        let mut f = vec![0.0; n * n * n];
        f[c + n * (c + n * c)] = 1.0;
        let mut filt = GaussianFilter::new(n, dx, fwhm);
        filt.apply(&mut f);
        let mut var = [0.0; 3];
        let mut sum = 0.0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let v = f[i + n * (j + n * k)];
                    sum += v;
                    let d = [
                        (i as f64 - c as f64) * dx,
                        (j as f64 - c as f64) * dx,
                        (k as f64 - c as f64) * dx,
                    ];
                    for a in 0..3 {
                        var[a] += v * d[a] * d[a];
                    }
                }
            }
        }
        (f, var, sum)
    }

    #[test]
    fn kernel_width_is_delta_f_as_fwhm_and_mass_is_kept() {
        // 128^3 paper mesh: dx = 62.5 um, delta_f = 8 d_p = 160 um (2.56 dx).
        let (n, dx, fwhm) = (32usize, 62.5e-6, 160e-6);
        let (f, var, sum) = impulse_moments(n, dx, fwhm);
        let sigma = sigma_from_fwhm(fwhm);
        assert_relative_eq!(sum, 1.0, max_relative = 1e-13);
        for v in var {
            assert_relative_eq!(v.sqrt(), sigma, max_relative = 1e-6);
        }
        assert!(f.iter().all(|&x| x > -1e-15), "kernel must be non-negative");
    }

    #[test]
    fn resolved_kernel_has_half_maximum_at_delta_f_over_two() {
        // With delta_f = 10 dx the lattice Gaussian is close to the continuous one: the measured
        // half maximum of the profile through the centre lies within 2 % of delta_f / 2.
        let (n, dx) = (48usize, 1.0);
        let fwhm = 10.0 * dx;
        let (f, _, _) = impulse_moments(n, dx, fwhm);
        let c = n / 2;
        let peak = f[c + n * (c + n * c)];
        let prof: Vec<f64> = (0..n).map(|i| f[i + n * (c + n * c)] / peak).collect();
        let mut r_half = 0.0;
        for i in c..n - 1 {
            if prof[i] >= 0.5 && prof[i + 1] < 0.5 {
                // interpolate ln(profile), exact for a Gaussian's parabola at this resolution
                let (a, b) = (prof[i].ln(), prof[i + 1].ln());
                let t = (0.5f64.ln() - a) / (b - a);
                r_half = (i - c) as f64 * dx + t * dx;
            }
        }
        assert_relative_eq!(r_half, fwhm / 2.0, max_relative = 0.02);
    }

    #[test]
    fn subgrid_width_is_still_exact_in_variance() {
        // 32^3 paper mesh: dx = 250 um > sigma = 68 um.
        let (n, dx, fwhm) = (16usize, 250e-6, 160e-6);
        let (f, var, sum) = impulse_moments(n, dx, fwhm);
        assert_relative_eq!(sum, 1.0, max_relative = 1e-13);
        for v in var {
            assert_relative_eq!(v.sqrt(), sigma_from_fwhm(fwhm), max_relative = 1e-9);
        }
        assert!(f.iter().all(|&x| x > -1e-15));
    }

    #[test]
    fn filter_is_linear_and_treats_axes_alike() {
        let n = 8usize;
        let mut a = vec![0.0; n * n * n];
        a[1 + n * (2 + n * 3)] = 1.0;
        let mut b = vec![0.0; n * n * n];
        b[3 + n * (1 + n * 2)] = 1.0; // cyclic permutation of the axes
        let mut filt = GaussianFilter::new(n, 1.0, 2.0);
        filt.apply(&mut a);
        filt.apply(&mut b);
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    // a(i,j,k) relative to (1,2,3) equals b(k,i,j) relative to (3,1,2)
                    let va = a[i + n * (j + n * k)];
                    let vb = b[k + n * (i + n * j)];
                    assert!((va - vb).abs() < 1e-15);
                }
            }
        }
    }
}
