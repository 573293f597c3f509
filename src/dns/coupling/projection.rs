//! Projection of particle data to the mesh, (2.17) and (2.18): trilinear extrapolation
//! ([`super::transfer`]) followed by the Gaussian filter ([`super::filter`]).
//!
//! * alpha = 1 - sum_i G(|x - x_i|) V_p (2.17), cell-centred.
//! * F_inter = -(1/rho) sum_i G(|x - x_i|) f_inter,i (2.18), on the u, v and w faces (m/s^2).
//!
//! Both steps keep the mesh sum equal to the particle sum to round-off, so
//! `sum_cells (1 - alpha) dx^3 = sum_i V_i` and `rho dx^3 sum_faces F_inter = -sum_i f_inter,i`:
//! what the particles gain the fluid loses.

use super::filter::{AxisMasks, FilterKernel, GaussianFilter};
use super::transfer::{Staggering, Stencil};

/// A mesh field that the [`Projector`] fills step after step, with the box it wrote last
/// time: the next projection then clears only that box instead of the whole field. The data
/// are read-only outside the projector, so the box always describes them.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectedField {
    data: Vec<f64>,
    /// Outside this box the field holds its background value (0, or 1 for alpha); None:
    /// anything, anywhere.
    written: Option<AxisMasks>,
}

impl ProjectedField {
    /// A field of `len` values, all `value`, with no box yet.
    pub fn new(len: usize, value: f64) -> Self {
        ProjectedField {
            data: vec![value; len],
            written: None,
        }
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// The k-planes of the box the projector wrote last (outside them the field holds its
    /// background value); None before the first boxed write.
    pub fn written_planes(&self) -> Option<&[bool]> {
        self.written.as_ref().map(|b| b.m[2].as_slice())
    }

    /// The first index whose value fails `ok`, searching only where the projector wrote last
    /// (outside that box the field holds its background value), or everywhere without a box.
    pub fn find_bad(&self, ok: impl Fn(f64) -> bool) -> Option<usize> {
        match &self.written {
            Some(b) => {
                let mut bad = None;
                b.for_each_run(|o, len| {
                    if bad.is_none() {
                        bad = self.data[o..o + len]
                            .iter()
                            .position(|x| !ok(*x))
                            .map(|i| o + i);
                    }
                });
                bad
            }
            None => self.data.iter().position(|x| !ok(*x)),
        }
    }
}

/// Holds the filter and scratch for projecting particle data to an `n`^3 periodic mesh.
///
/// Particle data reach only a box of the mesh (the deposit stencils, widened by the filter's
/// reach, [`GaussianFilter::reach`]); with [`ProjectedField`] outputs the projector zeroes,
/// filters and writes only there, and every value is the one the whole-field pass gives.
#[derive(Debug)]
pub struct Projector {
    n: usize,
    dx: f64,
    filter: GaussianFilter,
    /// The deposited (unfiltered 1 - alpha) field of the volume fraction.
    solid: ProjectedField,
}

impl Projector {
    /// A projector for `n`^3 cells of side `dx` (m) with filter width `delta_f` (FWHM, m).
    pub fn new(n: usize, dx: f64, delta_f: f64) -> Self {
        Self::with_kernel(n, dx, delta_f, FilterKernel::Gaussian)
    }

    /// A projector whose filter has the given kernel shape ([`FilterKernel`]).
    pub fn with_kernel(n: usize, dx: f64, delta_f: f64, kernel: FilterKernel) -> Self {
        Projector {
            n,
            dx,
            filter: GaussianFilter::with_kernel(n, dx, delta_f, kernel),
            solid: ProjectedField::new(n * n * n, 0.0),
        }
    }

    /// Mesh size.
    pub fn n(&self) -> usize {
        self.n
    }

    /// The box that the deposit stencils of particles at `pos` touch: per axis the
    /// coordinates floor(s - 1/2) .. floor(s - 1/2) + 2 with s = x/dx, which holds both the
    /// cell-centred and the face stencils.
    fn deposit_box(&self, pos: &[[f64; 3]]) -> AxisMasks {
        let n = self.n;
        let mut m = AxisMasks::empty(n);
        for x in pos {
            for (xd, md) in x.iter().zip(m.m.iter_mut()) {
                let lo = ((xd / self.dx) - 0.5).floor() as i64;
                for o in 0..3 {
                    md[(lo + o).rem_euclid(n as i64) as usize] = true;
                }
            }
        }
        m
    }

    /// Sets `field` to `value` inside `last` (everywhere for None).
    fn clear(field: &mut [f64], last: Option<&AxisMasks>, value: f64) {
        match last {
            Some(b) => b.for_each_run(|o, len| field[o..o + len].fill(value)),
            None => field.iter_mut().for_each(|a| *a = value),
        }
    }

    /// Fluid volume fraction (2.17) from particle positions and volumes (m^3), into `alpha`
    /// (the whole field is written).
    pub fn volume_fraction(&mut self, pos: &[[f64; 3]], volume: &[f64], alpha: &mut [f64]) {
        self.volume_fraction_impl(pos, volume, alpha, None);
    }

    /// [`Projector::volume_fraction`] into a field it filled before: only the box of the
    /// last and of the new data is written.
    pub fn volume_fraction_into(
        &mut self,
        pos: &[[f64; 3]],
        volume: &[f64],
        alpha: &mut ProjectedField,
    ) {
        let last = alpha.written.take();
        let b = self.volume_fraction_impl(pos, volume, &mut alpha.data, last.as_ref());
        alpha.written = Some(b);
    }

    /// Writes 1 - filtered deposit into `alpha` inside `last` and the new box (everywhere
    /// for `last` = None; outside them it is 1 already) and returns the new box.
    fn volume_fraction_impl(
        &mut self,
        pos: &[[f64; 3]],
        volume: &[f64],
        alpha: &mut [f64],
        last: Option<&AxisMasks>,
    ) -> AxisMasks {
        let n = self.n;
        assert_eq!(alpha.len(), n * n * n);
        let inv_cell = 1.0 / (self.dx * self.dx * self.dx);
        let mut solid = std::mem::replace(&mut self.solid, ProjectedField::new(0, 0.0));
        Self::clear(&mut solid.data, solid.written.as_ref(), 0.0);
        let input = self.deposit_box(pos);
        for (x, &v) in pos.iter().zip(volume) {
            Stencil::new(n, self.dx, Staggering::Cell, *x)
                .extrapolate(&mut solid.data, v * inv_cell);
        }
        self.filter.apply_within(&mut solid.data, &input);
        let out = self.filter.reach(&input);
        let one_minus = |a: &mut [f64], s: &[f64]| {
            for (a, s) in a.iter_mut().zip(s) {
                *a = 1.0 - *s;
            }
        };
        match last {
            Some(b) => b.union(&out).for_each_run(|o, len| {
                one_minus(&mut alpha[o..o + len], &solid.data[o..o + len]);
            }),
            None => one_minus(alpha, &solid.data),
        }
        solid.written = Some(out.clone());
        self.solid = solid;
        out
    }

    /// Interphase source (2.18) on the three face sets from the per-particle exchange force
    /// `force` (N, the force the fluid exerts on each particle, averaged over the fluid step) and
    /// the fluid density `rho` (the whole fields are written).
    pub fn interphase_source(
        &mut self,
        pos: &[[f64; 3]],
        force: &[[f64; 3]],
        rho: f64,
        out: [&mut [f64]; 3],
    ) {
        let input = self.deposit_box(pos);
        for (d, field) in out.into_iter().enumerate() {
            self.source_component(pos, force, rho, d, field, None, &input);
        }
    }

    /// [`Projector::interphase_source`] into fields it filled before: only their last box
    /// and the new one are written.
    pub fn interphase_source_into(
        &mut self,
        pos: &[[f64; 3]],
        force: &[[f64; 3]],
        rho: f64,
        out: &mut [ProjectedField; 3],
    ) {
        let input = self.deposit_box(pos);
        let reach = self.filter.reach(&input);
        for (d, f) in out.iter_mut().enumerate() {
            let last = f.written.take();
            self.source_component(pos, force, rho, d, &mut f.data, last.as_ref(), &input);
            f.written = Some(reach.clone());
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn source_component(
        &mut self,
        pos: &[[f64; 3]],
        force: &[[f64; 3]],
        rho: f64,
        d: usize,
        field: &mut [f64],
        last: Option<&AxisMasks>,
        input: &AxisMasks,
    ) {
        let n = self.n;
        assert_eq!(field.len(), n * n * n);
        let scale = -1.0 / (rho * self.dx * self.dx * self.dx);
        Self::clear(field, last, 0.0);
        let stag = Staggering::FACES[d];
        for (x, f) in pos.iter().zip(force) {
            Stencil::new(n, self.dx, stag, *x).extrapolate(field, f[d] * scale);
        }
        self.filter.apply_within(field, input);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    /// The boxed projection into kept fields equals the whole-field one, call after call, as
    /// a cluster of particles moves across the periodic boundary and then spreads out; a box
    /// is smaller than the mesh while the cluster is compact.
    #[test]
    fn projection_into_kept_fields_equals_whole_field_projection() {
        let (n, l) = (40usize, 8e-3);
        let dx = l / n as f64;
        let d_p = 20e-6;
        let vp = std::f64::consts::PI * d_p * d_p * d_p / 6.0;
        let c = n * n * n;
        let mut p_box = Projector::new(n, dx, 8.0 * d_p);
        let mut p_all = Projector::new(n, dx, 8.0 * d_p);
        let mut alpha = ProjectedField::new(c, 1.0);
        let mut fi: [ProjectedField; 3] = std::array::from_fn(|_| ProjectedField::new(c, 0.0));
        let mut seed = 0.37f64;
        let mut rnd = || {
            seed = (seed * 7919.3 + 0.113).fract();
            seed - 0.5
        };
        let base: Vec<[f64; 3]> = (0..60)
            .map(|_| [rnd() * 2e-4, rnd() * 2e-4, rnd() * 2e-4])
            .collect();
        for call in 0..6 {
            let spread = if call < 4 { 1.0 } else { 30.0 };
            let shift = [l - 1e-4 + call as f64 * 5e-5, 0.5 * l, 1e-5 * call as f64];
            let pos: Vec<[f64; 3]> = base
                .iter()
                .map(|x| std::array::from_fn(|d| (shift[d] + spread * x[d]).rem_euclid(l)))
                .collect();
            let force: Vec<[f64; 3]> = (0..pos.len()).map(|_| [rnd(), rnd(), rnd()]).collect();
            let vol = vec![vp; pos.len()];
            p_box.volume_fraction_into(&pos, &vol, &mut alpha);
            let mut a_ref = vec![0.3; c];
            p_all.volume_fraction(&pos, &vol, &mut a_ref);
            assert_eq!(alpha.as_slice(), &a_ref[..], "alpha, call {call}");
            p_box.interphase_source_into(&pos, &force, 1.2, &mut fi);
            let mut f_ref = [vec![0.7; c], vec![0.7; c], vec![0.7; c]];
            {
                let [a, b, e] = &mut f_ref;
                p_all.interphase_source(&pos, &force, 1.2, [a, b, e]);
            }
            for d in 0..3 {
                assert_eq!(fi[d].as_slice(), &f_ref[d][..], "F_inter {d}, call {call}");
            }
            if call == 0 {
                let b = alpha.written.as_ref().unwrap();
                let mut cells = 0;
                b.for_each_run(|_, len| cells += len);
                assert!(cells < c / 4, "box {cells} of {c} cells");
            }
        }
    }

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
