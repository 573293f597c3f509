//! Aggregate diagnostics of section 3.2, evaluated every fluid step.
//!
//! * The clump volume V_c = {x : alpha(x, t) < alpha_c} (alpha_c = 0.75 in the paper). Defined
//!   here as the *connected* region of cells with alpha < alpha_c (6-connected, periodic) that holds
//!   the most particles; a particle is in the clump when alpha interpolated to its centre is below
//!   alpha_c next to that region (the paper's alpha(x) at x = x_p; `diagnostics.clump_alpha`,
//!   [`ClumpAlpha`]), N_c their number. Satellite fragments that still reach alpha < alpha_c
//!   elsewhere are therefore not counted.
//! * R_g (3.1) about the clump's centre of mass (minimum-image unwrapped on the periodic box) and
//!   D_f from (3.2)-(3.3) solved as a nonlinear equation.
//! * The surface stress rho <|u'|^2>_c: the mean of `rho |u'[x_p]|^2` over the clump's particles,
//!   with u' the fluid velocity less its domain mean (section 3.2 defines it over all N_p
//!   particles while they are held, when both definitions coincide).
//! * The shell stress rho <|u'|^2>_shell: the same stress over the cells whose centres lie in a
//!   shell around the clump, R_s <= r < R_s + w about its centre of mass, with R_s = sqrt(5/3) R_g
//!   (the radius of a uniform sphere of that R_g) and u the cell-centred fluid velocity. The
//!   particle definition of section 3.2 samples the fluid *inside* the aggregate, which two-way
//!   coupling brings to rest with the particles: around the packed 128^3 aggregate it is
//!   0.1-0.6 % of the domain stress 3 rho u_rms^2, held or free, so it cannot tell a calm moment
//!   from a violent one; the shell samples the turbulence that meets the surface (this crate's
//!   reading of "the fluid stress at the aggregate surface" for the release rule).
//! * The particle-based largest cluster: connected components of the graph of pairs closer than
//!   a link distance (contact or cohesion range), a second measure of N_c that needs no mesh
//!   (found by [`morphology::clusters`], as R_g by [`morphology::gyration_radius`]).
//!
//! [`measure`] evaluates them all for one instant, [`resolve_measure`] picks the N_c measure at
//! release.

use super::case::{Case, ClumpAlpha, ClumpMeasure};
use super::output::Sample;
use super::state::{CoupledState, MeasureUsed};
use crate::dns::coupling::transfer::{Staggering, Stencil};
use crate::dns::dem::ParticleSet;
use crate::dns::dem::morphology::{self, Clusters};
use crate::dns::dem::neighbour::Domain;
use crate::dns::fluid::{FlowStats, FluidState};

/// The 6-connected periodic components of `{alpha < threshold}` on an `n`^3 grid, held only
/// for the cells in the set (an aggregate covers a few hundred of the grid's millions).
#[derive(Debug, Clone, Default)]
pub struct RegionLabels {
    /// The cells in the set, ascending.
    cells: Vec<usize>,
    /// Each cell's component: 0, 1, ... in order of first cell index.
    labels: Vec<u32>,
    /// Number of components.
    pub count: u32,
}

impl RegionLabels {
    /// The component of `cell`, or `u32::MAX` outside the set.
    pub fn get(&self, cell: usize) -> u32 {
        match self.cells.binary_search(&cell) {
            Ok(k) => self.labels[k],
            Err(_) => u32::MAX,
        }
    }
}

/// Labels of the 6-connected periodic components of `{alpha < threshold}` on an `n`^3 grid
/// ([`RegionLabels`]). The cells of the set are found plane by plane in parallel; the
/// labelling, a flood fill over them alone, is serial and in cell order.
pub fn label_regions(alpha: &[f64], n: usize, threshold: f64) -> RegionLabels {
    use rayon::prelude::*;
    let pl = (n * n).max(1);
    let cells: Vec<usize> = alpha
        .par_chunks(pl)
        .enumerate()
        .flat_map_iter(|(k, plane)| {
            let mut found = Vec::new();
            for (j, row) in plane.chunks(n.max(1)).enumerate() {
                // A branch-free test of the row first: most rows hold no cell of the set.
                if row.iter().fold(true, |t, a| t & (*a >= threshold)) {
                    continue;
                }
                for (i, a) in row.iter().enumerate() {
                    if *a < threshold {
                        found.push(k * pl + j * n + i);
                    }
                }
            }
            found
        })
        .collect();
    let mut labels = vec![u32::MAX; cells.len()];
    let mut count = 0u32;
    let mut stack = Vec::new();
    let find = |c: usize| cells.binary_search(&c).ok();
    for start in 0..cells.len() {
        if labels[start] != u32::MAX {
            continue;
        }
        labels[start] = count;
        stack.push(start);
        while let Some(s) = stack.pop() {
            let c = cells[s];
            let (i, j, k) = (c % n, (c / n) % n, c / (n * n));
            let nb = [
                ((i + 1) % n, j, k),
                ((i + n - 1) % n, j, k),
                (i, (j + 1) % n, k),
                (i, (j + n - 1) % n, k),
                (i, j, (k + 1) % n),
                (i, j, (k + n - 1) % n),
            ];
            for (a, b, e) in nb {
                if let Some(m) = find(a + n * (b + n * e))
                    && labels[m] == u32::MAX
                {
                    labels[m] = count;
                    stack.push(m);
                }
            }
        }
        count += 1;
    }
    RegionLabels {
        cells,
        labels,
        count,
    }
}

pub use crate::dns::fluid::grid::cell_of;

/// Indices of the particles in the clump V_c (see the module docs); empty when no cell has
/// alpha below the threshold. `at` says where alpha is read for a particle: its cell's value,
/// or alpha interpolated to its centre (see [`ClumpAlpha`]).
pub fn clump_members(
    alpha: &[f64],
    n: usize,
    dx: f64,
    threshold: f64,
    pos: &[[f64; 3]],
    at: ClumpAlpha,
) -> Vec<usize> {
    let label = label_regions(alpha, n, threshold);
    let count = label.count;
    if count == 0 {
        return Vec::new();
    }
    let mut tally = vec![0usize; count as usize];
    let cells: Vec<u32> = pos.iter().map(|x| label.get(cell_of(*x, n, dx))).collect();
    for &l in &cells {
        if l != u32::MAX {
            tally[l as usize] += 1;
        }
    }
    // the region holding most particles; ties go to the lowest label (deterministic)
    let best = (0..count as usize)
        .max_by(|&a, &b| tally[a].cmp(&tally[b]).then(b.cmp(&a)))
        .unwrap_or(0) as u32;
    if tally[best as usize] == 0 {
        return Vec::new();
    }
    match at {
        ClumpAlpha::Cell => (0..pos.len()).filter(|&p| cells[p] == best).collect(),
        // alpha(x_p) < threshold, x_p next to the region (one of its eight interpolation cells
        // in it): the region's connectivity as before, the boundary where alpha crosses.
        ClumpAlpha::Interpolated => (0..pos.len())
            .filter(|&p| {
                let st = Stencil::new(n, dx, Staggering::Cell, pos[p]);
                st.interpolate(alpha) < threshold && st.idx.iter().any(|&c| label.get(c) == best)
            })
            .collect(),
    }
}

/// Positions of `members` unwrapped to one periodic image around the first member (the clump
/// must be smaller than half the box), box side `l`.
pub fn unwrap(pos: &[[f64; 3]], members: &[usize], l: f64) -> Vec<[f64; 3]> {
    let Some(&first) = members.first() else {
        return Vec::new();
    };
    let r = pos[first];
    // unwrap about the first member, then once more about the provisional centre
    let mut out: Vec<[f64; 3]> = members
        .iter()
        .map(|&m| {
            let mut x = pos[m];
            for d in 0..3 {
                x[d] = r[d] + min_image(x[d] - r[d], l);
            }
            x
        })
        .collect();
    let c = centre(&out);
    for x in out.iter_mut() {
        for d in 0..3 {
            x[d] = c[d] + min_image(x[d] - c[d], l);
        }
    }
    out
}

#[inline]
fn min_image(d: f64, l: f64) -> f64 {
    d - l * (d / l).round()
}

fn centre(x: &[[f64; 3]]) -> [f64; 3] {
    let mut c = [0.0; 3];
    for p in x {
        for d in 0..3 {
            c[d] += p[d];
        }
    }
    let n = x.len().max(1) as f64;
    [c[0] / n, c[1] / n, c[2] / n]
}

pub use crate::dns::dem::morphology::gyration_radius;

pub use crate::dns::dem::morphology::fractal_prefactor;

/// Fractal dimension D_f solving (3.2)-(3.3) (by `dem::morphology::fractal_dimension`);
/// `None` where it is undefined (fewer than two particles, 2 R_g <= d_p, or no root in [1, 3.5]).
pub fn fractal_dimension(n_c: usize, r_g: f64, d_p: f64) -> Option<f64> {
    crate::dns::dem::morphology::fractal_dimension(n_c, r_g, d_p).ok()
}

/// The connected clusters of particles whose centres are closer than `link_over_dp` times
/// the pair's equal-size diameter (equal spheres: a link distance of `link_over_dp` d_p, a
/// surface gap of (`link_over_dp` - 1) d_p) on the periodic box of side `l`
/// ([`morphology::clusters`]): label 0 is the largest cluster, ties by the smallest member
/// index.
pub fn particle_clusters(particles: &ParticleSet, link_over_dp: f64, l: f64) -> Clusters {
    morphology::clusters(particles, link_over_dp - 1.0, Domain::Periodic(l))
}

/// Surface stress rho <|u'|^2> over the given interpolated fluid velocities (u' = u - `mean`), Pa.
pub fn surface_stress(rho: f64, u_at_particles: &[[f64; 3]], mean: [f64; 3]) -> f64 {
    if u_at_particles.is_empty() {
        return 0.0;
    }
    let s: f64 = u_at_particles
        .iter()
        .map(|u| (u[0] - mean[0]).powi(2) + (u[1] - mean[1]).powi(2) + (u[2] - mean[2]).powi(2))
        .sum();
    rho * s / u_at_particles.len() as f64
}

/// Mean slip |u - v| of a clump's particles by depth below its surface: (surface, interior).
///
/// `x` are the members' unwrapped positions, `u` the fluid velocity interpolated to them and `v`
/// their velocities. The clump is taken as the sphere of radius R_s = sqrt(5/3) R_g about its
/// centre of mass (a uniform sphere's radius from its gyration radius); a particle whose centre
/// lies within `depth` of that surface (r > R_s - depth) is a surface particle, one deeper than
/// 2 `depth` (r < R_s - 2 depth) is interior; the layer between is in neither, so the two
/// means do not blur into each other. This measures the shielding of section 3 and figure 13:
/// with two-way coupling "null drag for all of the particles except those near the surface".
/// NaN for a class with no particle.
pub fn slip_by_depth(x: &[[f64; 3]], u: &[[f64; 3]], v: &[[f64; 3]], depth: f64) -> (f64, f64) {
    let m = x.len();
    if m == 0 {
        return (f64::NAN, f64::NAN);
    }
    let c: [f64; 3] = std::array::from_fn(|d| x.iter().map(|p| p[d]).sum::<f64>() / m as f64);
    let r2 = |p: &[f64; 3]| (0..3).map(|d| (p[d] - c[d]).powi(2)).sum::<f64>();
    let r_s = ((5.0 / 3.0) * x.iter().map(r2).sum::<f64>() / m as f64).sqrt();
    let (mut surf, mut ns, mut inner, mut ni) = (0.0, 0usize, 0.0, 0usize);
    for i in 0..m {
        let r = r2(&x[i]).sqrt();
        let slip = (0..3)
            .map(|d| (u[i][d] - v[i][d]).powi(2))
            .sum::<f64>()
            .sqrt();
        if r > r_s - depth {
            surf += slip;
            ns += 1;
        } else if r < r_s - 2.0 * depth {
            inner += slip;
            ni += 1;
        }
    }
    let mean = |s: f64, k: usize| if k == 0 { f64::NAN } else { s / k as f64 };
    (mean(surf, ns), mean(inner, ni))
}

/// The shell stress rho <|u - `mean`|^2> over the cells of an `n`^3 periodic grid of spacing
/// `dx` whose centres lie at a minimum-image distance r from `centre` with `r_in` <= r <
/// `r_in` + `width`; `uvw` are the face velocities (cell (i, j, k) has its faces at indices i and
/// i + 1, ...), averaged to the cell centre. NaN when no cell centre lies in the shell.
#[allow(clippy::too_many_arguments)]
pub fn shell_stress(
    rho: f64,
    n: usize,
    dx: f64,
    uvw: [&[f64]; 3],
    mean: [f64; 3],
    centre: [f64; 3],
    r_in: f64,
    width: f64,
) -> f64 {
    let l = n as f64 * dx;
    let r_out = r_in + width;
    // cell indices around the centre per axis: each cell once, the whole axis if the shell
    // reaches that far
    let reach = (r_out / dx).ceil() as i64 + 1;
    let axis = |d: usize| -> Vec<i64> {
        if 2 * reach + 1 >= n as i64 {
            (0..n as i64).collect()
        } else {
            let c = (centre[d] / dx - 0.5).round() as i64;
            (c - reach..=c + reach).collect()
        }
    };
    let (ax, ay, az) = (axis(0), axis(1), axis(2));
    let wrap = |i: i64| i.rem_euclid(n as i64) as usize;
    let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
    let (mut sum, mut cells) = (0.0, 0usize);
    for &ck in &az {
        for &cj in &ay {
            for &ci in &ax {
                let ijk = [ci, cj, ck];
                let mut r2 = 0.0;
                for d in 0..3 {
                    let mut s = (ijk[d] as f64 + 0.5) * dx - centre[d];
                    s -= l * (s / l).round();
                    r2 += s * s;
                }
                let r = r2.sqrt();
                if r < r_in || r >= r_out {
                    continue;
                }
                let (i, j, k) = (wrap(ci), wrap(cj), wrap(ck));
                let up = [
                    id(wrap(ci + 1), j, k),
                    id(i, wrap(cj + 1), k),
                    id(i, j, wrap(ck + 1)),
                ];
                let here = id(i, j, k);
                let mut e = 0.0;
                for d in 0..3 {
                    let u = 0.5 * (uvw[d][here] + uvw[d][up[d]]) - mean[d];
                    e += u * u;
                }
                sum += e;
                cells += 1;
            }
        }
    }
    if cells == 0 {
        f64::NAN
    } else {
        rho * sum / cells as f64
    }
}

/// The clump diagnostics of one instant ([`measure`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ClumpStats {
    /// The clump's particles.
    pub members: Vec<usize>,
    /// Size of the largest particle cluster.
    pub largest_cluster: usize,
    /// R_g / d_p (3.1).
    pub r_g_over_dp: f64,
    /// D_f (3.2)-(3.3); NaN where undefined.
    pub d_f: f64,
    /// rho <|u'|^2> over the clump's particles (section 3.2), Pa.
    pub surface_stress: f64,
    /// rho <|u'|^2> over the shell of cells around the clump ([`shell_stress`]), Pa.
    pub shell_stress: f64,
    /// Granular temperature about the clump's mean velocity, m^2/s^2.
    pub granular_temperature: f64,
    /// Mean slip of the surface and interior particles ([`slip_by_depth`]), m/s.
    pub slip: (f64, f64),
}

/// Diagnostics of one instant: N_c, R_g, D_f, surface and shell stress, largest cluster, Theta.
pub fn measure(
    case: &Case,
    fluid: &FluidState,
    alpha: &[f64],
    particles: &ParticleSet,
    which: MeasureUsed,
) -> ClumpStats {
    let grid = fluid.grid;
    let (n, dx, l) = (grid.n, grid.dx(), grid.l);
    let d_p = case.particle.diameter;
    let clusters = particle_clusters(particles, case.diagnostics.link_over_dp, l);
    let members = match which {
        MeasureUsed::Alpha => clump_members(
            alpha,
            n,
            dx,
            case.diagnostics.alpha_threshold,
            &particles.pos,
            case.diagnostics.clump_alpha,
        ),
        // label 0: the largest cluster, ties by the smallest member index
        MeasureUsed::Cluster if clusters.largest() > 0 => (0..particles.len())
            .filter(|&i| clusters.label[i] == 0)
            .collect(),
        MeasureUsed::Cluster => Vec::new(),
    };
    let x = unwrap(&particles.pos, &members, l);
    let rg = gyration_radius(&x);
    let d_f = fractal_dimension(members.len(), rg, d_p).unwrap_or(f64::NAN);
    // surface stress: rho |u'|^2 at the members, u' = u - <u>
    let mean = |a: &[f64]| crate::dns::fluid::reduce::grid_sum(a, n * n) / a.len() as f64;
    let umean = [mean(&fluid.u), mean(&fluid.v), mean(&fluid.w)];
    let uvw = [&fluid.u, &fluid.v, &fluid.w];
    let at: Vec<[f64; 3]> = members
        .iter()
        .map(|&i| {
            let mut u = [0.0; 3];
            for (d, stag) in Staggering::FACES.into_iter().enumerate() {
                u[d] = Stencil::new(n, dx, stag, particles.pos[i]).interpolate(uvw[d]);
            }
            u
        })
        .collect();
    let stress = surface_stress(case.fluid.density, &at, umean);
    let vel: Vec<[f64; 3]> = members.iter().map(|&i| particles.vel[i]).collect();
    let slip = slip_by_depth(&x, &at, &vel, case.diagnostics.surface_depth_over_dp * d_p);
    // shell stress about the clump's centre of mass (the unwrapped positions' mean, back in the box)
    let shell = if x.is_empty() || !rg.is_finite() {
        f64::NAN
    } else {
        let m = x.len() as f64;
        let centre: [f64; 3] =
            std::array::from_fn(|d| (x.iter().map(|p| p[d]).sum::<f64>() / m).rem_euclid(l));
        shell_stress(
            case.fluid.density,
            n,
            dx,
            [&fluid.u, &fluid.v, &fluid.w],
            umean,
            centre,
            (5.0f64 / 3.0).sqrt() * rg,
            (case.diagnostics.shell_width_over_dp * d_p).max(2.0 * dx),
        )
    };
    // granular temperature about the members' mean velocity
    let theta = if members.is_empty() {
        0.0
    } else {
        let m = members.len() as f64;
        let mut vm = [0.0; 3];
        for &i in &members {
            for (a, v) in vm.iter_mut().zip(particles.vel[i]) {
                *a += v / m;
            }
        }
        members
            .iter()
            .map(|&i| {
                (0..3)
                    .map(|d| (particles.vel[i][d] - vm[d]).powi(2))
                    .sum::<f64>()
            })
            .sum::<f64>()
            / (3.0 * m)
    };
    ClumpStats {
        members,
        largest_cluster: clusters.largest(),
        r_g_over_dp: rg / d_p,
        d_f,
        surface_stress: stress,
        shell_stress: shell,
        granular_temperature: theta,
        slip,
    }
}

/// The N_c measure of a run, resolved at release from `diagnostics.clump_measure`: "auto" takes
/// the alpha < threshold clump where it holds at least half the particles (grids that resolve
/// the aggregate), else the largest cluster (grids too coarse for it).
pub fn resolve_measure(
    case: &Case,
    fluid: &FluidState,
    alpha: &[f64],
    particles: &ParticleSet,
) -> MeasureUsed {
    match case.diagnostics.clump_measure {
        ClumpMeasure::Alpha => MeasureUsed::Alpha,
        ClumpMeasure::Cluster => MeasureUsed::Cluster,
        ClumpMeasure::Auto => {
            // only the alpha clump's size decides: not the whole measure of that instant
            let g = fluid.grid;
            let d = &case.diagnostics;
            let m_alpha = clump_members(
                alpha,
                g.n,
                g.dx(),
                d.alpha_threshold,
                &particles.pos,
                d.clump_alpha,
            );
            if 2 * m_alpha.len() >= particles.len() {
                MeasureUsed::Alpha
            } else {
                MeasureUsed::Cluster
            }
        }
    }
}

/// The sample of this step after release: the clump diagnostics by the run's measure and the
/// flow statistics.
pub(super) fn sample(
    case: &Case,
    st: &CoupledState,
    alpha: &[f64],
    stats: &FlowStats,
    domain_stress: f64,
) -> Sample {
    let c = measure(case, &st.fluid, alpha, &st.particles, st.record.measure);
    let t = st.fluid.time - st.record.release_time;
    Sample {
        t,
        t_over_tau_f: t / st.record.tau_f0,
        n_c: c.members.len(),
        r_g_over_dp: c.r_g_over_dp,
        d_f: c.d_f,
        surface_stress: c.surface_stress,
        largest_cluster: c.largest_cluster,
        re_lambda: stats.re_lambda,
        u_rms: stats.u_rms,
        epsilon: stats.epsilon,
        domain_stress,
        granular_temperature: c.granular_temperature,
        shell_stress: c.shell_stress,
        slip_surface: c.slip.0,
        slip_interior: c.slip.1,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn fractal_dimension_matches_the_papers_packing_numbers() {
        // With (3.3), N = 5484 and D_f = 2.94 go with R_g/d_p = 7.97 (field notes); invert it.
        let d_p = 20e-6;
        let d_f = 2.94;
        let ratio = (5484.0 / fractal_prefactor(d_f)).powf(1.0 / d_f);
        let r_g = ratio * d_p / 2.0;
        assert_relative_eq!(r_g / d_p, 7.97, max_relative = 2e-3);
        let solved = fractal_dimension(5484, r_g, d_p).unwrap();
        assert_relative_eq!(solved, 2.94, max_relative = 1e-9);
        assert_relative_eq!(
            fractal_dimension(5484, 7.625 * d_p, d_p).unwrap(),
            2.99,
            max_relative = 2e-3
        );
        assert!(fractal_dimension(1, 1e-5, d_p).is_none());
    }

    /// A reproducible uniform [0, 1) sequence (a 64-bit LCG) for the tests' particle clouds.
    fn uniform(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A smooth ball of alpha (0.4 inside, 1 outside, alpha = 0.75 at r = 6 cells) and the
    /// particles of a fixed cloud, moved together by fractions of a cell: the exact count
    /// (alpha of the analytic profile at each particle) does not change, the interpolated
    /// measure follows it, the cell measure jumps as surface cells cross the threshold.
    #[test]
    fn interpolated_alpha_keeps_n_c_of_a_moving_ball_where_the_cell_value_jumps() {
        let (n, dx) = (32usize, 1.0);
        let profile = |r: f64| 0.4 + 0.6 / (1.0 + (-(r - 6.0 - 0.5) / 0.6).exp());
        let mut next = uniform(7);
        let cloud: Vec<[f64; 3]> = (0..20_000)
            .map(|_| {
                [
                    next() * 16.0 - 8.0,
                    next() * 16.0 - 8.0,
                    next() * 16.0 - 8.0,
                ]
            })
            .collect();
        let (mut cell, mut interp, mut exact) = (Vec::new(), Vec::new(), Vec::new());
        for k in 0..8 {
            let c = [
                16.0 + 0.13 * k as f64,
                16.0 + 0.29 * k as f64,
                16.0 + 0.07 * k as f64,
            ];
            let r = |x: [f64; 3]| {
                ((x[0] - c[0]).powi(2) + (x[1] - c[1]).powi(2) + (x[2] - c[2]).powi(2)).sqrt()
            };
            let alpha: Vec<f64> = (0..n * n * n)
                .map(|m| {
                    let (i, j, l) = (m % n, (m / n) % n, m / (n * n));
                    profile(r([i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5]))
                })
                .collect();
            let pos: Vec<[f64; 3]> = cloud
                .iter()
                .map(|p| [p[0] + c[0], p[1] + c[1], p[2] + c[2]])
                .collect();
            exact.push(pos.iter().filter(|&&x| profile(r(x)) < 0.75).count() as f64);
            cell.push(clump_members(&alpha, n, dx, 0.75, &pos, ClumpAlpha::Cell).len() as f64);
            interp.push(
                clump_members(&alpha, n, dx, 0.75, &pos, ClumpAlpha::Interpolated).len() as f64,
            );
        }
        let spread = |v: &[f64]| {
            let (lo, hi) = v
                .iter()
                .fold((f64::MAX, f64::MIN), |a, &x| (a.0.min(x), a.1.max(x)));
            (hi - lo) / exact[0]
        };
        assert_eq!(spread(&exact), 0.0, "{exact:?}");
        let worst = interp
            .iter()
            .zip(&exact)
            .map(|(a, b)| (a - b).abs() / b)
            .fold(0.0, f64::max);
        assert!(worst < 0.005, "interpolated {interp:?} against {exact:?}");
        assert!(
            spread(&cell) > 4.0 * spread(&interp),
            "cell {cell:?}, interpolated {interp:?}"
        );
    }

    #[test]
    fn regions_connect_across_the_periodic_boundary() {
        let n = 6;
        let mut a = vec![1.0; n * n * n];
        a[0] = 0.5; // (0,0,0)
        a[n - 1] = 0.5; // (5,0,0): neighbour of (0,0,0) through the boundary
        a[3 + n * (3 + n * 3)] = 0.1; // isolated
        let lab = label_regions(&a, n, 0.75);
        assert_eq!(lab.count, 2);
        assert_eq!(lab.get(0), lab.get(n - 1));
        assert_ne!(lab.get(0), lab.get(3 + n * (3 + n * 3)));
        assert_eq!(lab.get(1), u32::MAX);
        // clump = the region with most particles
        let dx = 1.0;
        let pos = vec![
            [0.5, 0.5, 0.5],
            [5.5, 0.2, 0.9],
            [3.5, 3.5, 3.5],
            [2.0, 2.0, 2.0],
        ];
        assert_eq!(
            clump_members(&a, n, dx, 0.75, &pos, ClumpAlpha::Cell),
            vec![0, 1]
        );
    }

    #[test]
    fn gyration_radius_of_unwrapped_pair_across_boundary() {
        let l = 1.0;
        let pos = vec![[0.01, 0.5, 0.5], [0.99, 0.5, 0.5]];
        let x = unwrap(&pos, &[0, 1], l);
        assert_relative_eq!(gyration_radius(&x), 0.01, max_relative = 1e-9);
    }

    #[test]
    fn particle_clusters_equal_brute_force() {
        let mut r = uniform(3);
        let l = 1.0;
        let pos: Vec<[f64; 3]> = (0..400).map(|_| [r(), r(), r()]).collect();
        let (link_over_dp, d_p) = (1.25, 0.064);
        let link = link_over_dp * d_p;
        let set = ParticleSet::equal_spheres(pos.clone(), d_p, 1.0).unwrap();
        let c = particle_clusters(&set, link_over_dp, l);
        let lab = &c.label;
        // brute force union-find
        let np = pos.len();
        let mut comp: Vec<usize> = (0..np).collect();
        loop {
            let mut changed = false;
            for i in 0..np {
                for j in 0..np {
                    let mut r2 = 0.0;
                    for (a, b) in pos[j].iter().zip(&pos[i]) {
                        let s = min_image(a - b, l);
                        r2 += s * s;
                    }
                    if r2 < link * link && comp[j] > comp[i] {
                        comp[j] = comp[i];
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        for i in 0..np {
            for j in 0..np {
                assert_eq!(lab[i] == lab[j], comp[i] == comp[j]);
            }
        }
        let mut sizes = std::collections::HashMap::new();
        for c in comp {
            *sizes.entry(c).or_insert(0usize) += 1;
        }
        let largest = *sizes.values().max().unwrap();
        assert_eq!(c.largest(), largest);
        assert!(largest > 1 && largest < np);
        assert!(lab.iter().filter(|&&x| x == 0).count() == largest);
    }

    /// Faces of the shell cells carry (1, 2, 2), all others 0: the shell stress is exactly
    /// rho |(1, 2, 2) - mean|^2, so any cell counted inside or outside the shell (whose centre
    /// value is 0 or half a face value) would lower it; the shell wraps the periodic corner.
    #[test]
    fn shell_stress_counts_the_shell_only() {
        let (n, dx) = (24usize, 1.0);
        let centre = [0.3, 23.6, 12.0];
        let (r_in, width) = (4.0, 3.0);
        let id = |i: usize, j: usize, k: usize| i % n + n * (j % n + n * (k % n));
        let mut f = [
            vec![0.0; n * n * n],
            vec![0.0; n * n * n],
            vec![0.0; n * n * n],
        ];
        let mut in_shell = 0;
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    let mut r2 = 0.0;
                    for (x, c) in [i, j, k].into_iter().zip(centre) {
                        let mut s = x as f64 + 0.5 - c;
                        s -= n as f64 * (s / n as f64).round();
                        r2 += s * s;
                    }
                    if (r_in..r_in + width).contains(&r2.sqrt()) {
                        in_shell += 1;
                        let up = [id(i + 1, j, k), id(i, j + 1, k), id(i, j, k + 1)];
                        for (d, v) in [1.0, 2.0, 2.0].into_iter().enumerate() {
                            f[d][id(i, j, k)] = v;
                            f[d][up[d]] = v;
                        }
                    }
                }
            }
        }
        assert!(in_shell > 100);
        let uvw = [&f[0][..], &f[1][..], &f[2][..]];
        let got = shell_stress(1.2, n, dx, uvw, [0.5, 0.0, 0.0], centre, r_in, width);
        assert_relative_eq!(got, 1.2 * 8.25, max_relative = 1e-13);
        assert!(shell_stress(1.2, n, dx, uvw, [0.0; 3], centre, 30.0, 1.0).is_nan());
    }

    #[test]
    fn slip_by_depth_separates_the_surface_from_the_interior() {
        // a packed sphere of radius 10 on a unit lattice: fluid at rest outside, the particles
        // moving at 1 near the surface and 0.1 inside
        let mut x = Vec::new();
        for i in -10i32..=10 {
            for j in -10i32..=10 {
                for k in -10i32..=10 {
                    if i * i + j * j + k * k <= 100 {
                        x.push([i as f64, j as f64, k as f64]);
                    }
                }
            }
        }
        let r_s = {
            let m = x.len() as f64;
            ((5.0 / 3.0)
                * x.iter()
                    .map(|p| p[0] * p[0] + p[1] * p[1] + p[2] * p[2])
                    .sum::<f64>()
                / m)
                .sqrt()
        };
        let u = vec![[0.0; 3]; x.len()];
        let v: Vec<[f64; 3]> = x
            .iter()
            .map(|p| {
                let r = (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt();
                if r > r_s - 2.0 {
                    [0.0, 1.0, 0.0]
                } else {
                    [0.0, 0.0, 0.1]
                }
            })
            .collect();
        let (s, i) = slip_by_depth(&x, &u, &v, 2.0);
        assert!((s - 1.0).abs() < 1e-12, "surface {s}");
        assert!((i - 0.1).abs() < 1e-12, "interior {i}");
        let (s, i) = slip_by_depth(&[], &[], &[], 2.0);
        assert!(s.is_nan() && i.is_nan());
    }

    #[test]
    fn surface_stress_of_uniform_fluctuation() {
        let u = vec![[1.0, 2.0, 2.0]; 5];
        assert_relative_eq!(
            surface_stress(1.2, &u, [1.0, 0.0, 0.0]),
            1.2 * 8.0,
            max_relative = 1e-14
        );
    }
}
