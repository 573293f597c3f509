//! Projection of particle data to the mesh, (2.17) and (2.18): trilinear extrapolation
//! ([`super::transfer`]) followed by the Gaussian filter ([`super::filter`]).
//!
//! * alpha = 1 - sum_i G(|x - x_i|) V_p (2.17), cell-centred.
//! * F_inter = -(1/rho) sum_i G(|x - x_i|) f_inter,i (2.18), on the u, v and w faces (m/s^2).
//!
//! Both steps keep the mesh sum equal to the particle sum to round-off, so
//! `sum_cells (1 - alpha) dx^3 = sum_i V_i` and `rho dx^3 sum_faces F_inter = -sum_i f_inter,i`:
//! what the particles gain the fluid loses.

use super::filter::GaussianFilter;
use super::transfer::{Staggering, Stencil};

/// Holds the filter and scratch for projecting particle data to an `n`^3 periodic mesh.
#[derive(Debug)]
pub struct Projector {
    n: usize,
    dx: f64,
    filter: GaussianFilter,
}

impl Projector {
    /// A projector for `n`^3 cells of side `dx` (m) with filter width `delta_f` (FWHM, m).
    pub fn new(n: usize, dx: f64, delta_f: f64) -> Self {
        Projector {
            n,
            dx,
            filter: GaussianFilter::new(n, dx, delta_f),
        }
    }

    /// Mesh size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// Fluid volume fraction (2.17) from particle positions and volumes (m^3), into `alpha`.
    pub fn volume_fraction(&mut self, pos: &[[f64; 3]], volume: &[f64], alpha: &mut [f64]) {
        let n = self.n;
        assert_eq!(alpha.len(), n * n * n);
        alpha.iter_mut().for_each(|a| *a = 0.0);
        let inv_cell = 1.0 / (self.dx * self.dx * self.dx);
        for (x, &v) in pos.iter().zip(volume) {
            Stencil::new(n, self.dx, Staggering::Cell, *x).extrapolate(alpha, v * inv_cell);
        }
        self.filter.apply(alpha);
        alpha.iter_mut().for_each(|a| *a = 1.0 - *a);
    }

    /// Interphase source (2.18) on the three face sets from the per-particle exchange force
    /// `force` (N, the force the fluid exerts on each particle, averaged over the fluid step) and
    /// the fluid density `rho`.
    pub fn interphase_source(
        &mut self,
        pos: &[[f64; 3]],
        force: &[[f64; 3]],
        rho: f64,
        out: [&mut [f64]; 3],
    ) {
        let n = self.n;
        let scale = -1.0 / (rho * self.dx * self.dx * self.dx);
        for (d, field) in out.into_iter().enumerate() {
            assert_eq!(field.len(), n * n * n);
            field.iter_mut().for_each(|a| *a = 0.0);
            let stag = Staggering::FACES[d];
            for (x, f) in pos.iter().zip(force) {
                Stencil::new(n, self.dx, stag, *x).extrapolate(field, f[d] * scale);
            }
            self.filter.apply(field);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn alpha_integral_is_one_minus_particle_volume() {
        let (n, l) = (16usize, 8e-3);
        let dx = l / n as f64;
        let d_p: f64 = 20e-6;
        let vp = std::f64::consts::PI * d_p.powi(3) / 6.0;
        let mut pos = Vec::new();
        // a dense cubic block of 10^3 particles near a corner (crosses the periodic boundary)
        for k in 0..10 {
            for j in 0..10 {
                for i in 0..10 {
                    pos.push([
                        -50e-6 + i as f64 * d_p,
                        l - 30e-6 + j as f64 * d_p,
                        3e-3 + k as f64 * d_p,
                    ]);
                }
            }
        }
        let vol = vec![vp; pos.len()];
        let mut p = Projector::new(n, dx, 8.0 * d_p);
        let mut alpha = vec![0.0; n * n * n];
        p.volume_fraction(&pos, &vol, &mut alpha);
        let mean: f64 = alpha.iter().sum::<f64>() / (n * n * n) as f64;
        let expect = 1.0 - pos.len() as f64 * vp / (l * l * l);
        assert!((mean - expect).abs() < 1e-15 * 10.0, "{mean} vs {expect}");
        assert!(alpha.iter().all(|&a| a <= 1.0 + 1e-15 && a > 0.0));
    }

    #[test]
    fn interphase_source_sums_to_minus_particle_force() {
        let (n, l) = (12usize, 1e-3);
        let dx = l / n as f64;
        let rho = 1.2;
        let pos = vec![
            [1e-5, 5e-4, 9.99e-4],
            [3.3e-4, 1e-4, 2e-4],
            [7e-4, 7e-4, 7e-4],
        ];
        let force = vec![
            [1e-9, -2e-9, 3e-10],
            [-4e-9, 1e-9, 0.0],
            [2e-9, 2e-9, -5e-9],
        ];
        let mut p = Projector::new(n, dx, 1.6e-4);
        let mut fx = vec![0.0; n * n * n];
        let mut fy = fx.clone();
        let mut fz = fx.clone();
        p.interphase_source(&pos, &force, rho, [&mut fx, &mut fy, &mut fz]);
        for (d, f) in [&fx, &fy, &fz].into_iter().enumerate() {
            let mesh: f64 = f.iter().sum::<f64>() * rho * dx * dx * dx;
            let parts: f64 = force.iter().map(|g| g[d]).sum();
            assert_relative_eq!(mesh, -parts, max_relative = 1e-12);
        }
    }
}
