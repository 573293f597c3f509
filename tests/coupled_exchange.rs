//! Two-way exchange of the coupled step: momentum conservation, the drag time constant, the
//! exponential mean mode against the explicit one in a dense cluster, and the shielding inside a
//! held aggregate (two-way against one-way coupling).

use gtab::dns::coupling::drag::response_time;
use gtab::dns::coupling::step::CoupledStepper;
use gtab::dns::coupling::transfer::{Staggering, interpolate};
use gtab::dns::dem::ParticleSet;
use gtab::dns::fluid::{
    FluidSolver, FluidState, ForcingTarget, Grid, InitialSpectrum, random_solenoidal,
};
use gtab::dns::run::case::Case;
use gtab::dns::run::{coupling_params, fluid_params, particle_params};

fn case(text: &str) -> Case {
    Case::from_toml(text, "test").unwrap()
}

fn stepper(case: &Case, forcing: Option<ForcingTarget>) -> CoupledStepper {
    let grid = Grid::new(case.grid(), case.box_length()).unwrap();
    let mut fp = fluid_params(case);
    if let Some(f) = forcing {
        fp.forcing.target = f;
    }
    let solver = FluidSolver::new(&grid, &fp).unwrap();
    let mut s = CoupledStepper::new(coupling_params(case), solver);
    s.set_particle_params(particle_params(case, 0.0).unwrap());
    s
}

/// A random solenoidal field of kinetic energy `tke` (m^2/s^2) peaked at mode 2 on the
/// stepper's grid.
fn turbulence(st: &mut CoupledStepper, tke: f64, seed: u64) -> FluidState {
    let grid = *st.fluid.grid();
    random_solenoidal(
        &grid,
        &InitialSpectrum {
            tke,
            peak_mode: 2.0,
        },
        seed,
        &mut st.fluid,
    )
}

fn lcg(seed: &mut u64) -> f64 {
    *seed = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    (*seed >> 11) as f64 / (1u64 << 53) as f64
}

/// rho dx^3 sum over faces of alpha_face u, alpha on a face the mean of its two cells.
#[allow(clippy::needless_range_loop)]
fn fluid_momentum(f: &FluidState, rho: f64) -> [f64; 3] {
    let n = f.grid.n;
    let dv = f.grid.dx().powi(3);
    let uvw = [&f.u, &f.v, &f.w];
    let stride = [1, n, n * n];
    let mut p = [0.0; 3];
    for d in 0..3 {
        for idx in 0..n * n * n {
            let c = (idx / stride[d]) % n;
            let lower = if c == 0 {
                idx + (n - 1) * stride[d]
            } else {
                idx - stride[d]
            };
            p[d] += rho * dv * 0.5 * (f.alpha[idx] + f.alpha[lower]) * uvw[d][idx];
        }
    }
    p
}

#[test]
fn fluid_plus_particles_momentum_changes_only_by_the_forcing_impulse() {
    momentum_changes_only_by_the_forcing_impulse("mean_mode = \"explicit\"");
}

#[test]
fn with_the_exponential_mean_mode_momentum_changes_only_by_the_forcing_impulse() {
    momentum_changes_only_by_the_forcing_impulse("mean_mode = \"exponential\"");
}

#[test]
fn with_the_fluid_sampled_at_the_step_start_momentum_changes_only_by_the_forcing_impulse() {
    for mode in ["explicit", "exponential"] {
        momentum_changes_only_by_the_forcing_impulse(&format!(
            "mean_mode = \"{mode}\"\nfluid_sampling = \"step_start\""
        ));
    }
}

#[test]
fn with_the_balance_lambda_of_the_stencil_mass_momentum_changes_only_by_the_forcing_impulse() {
    momentum_changes_only_by_the_forcing_impulse(
        "mean_mode = \"exponential\"\nbalance_lambda = \"stencil_mass\"",
    );
}

/// `coupling`: the lines of the case's `[coupling]` table.
fn momentum_changes_only_by_the_forcing_impulse(coupling: &str) {
    let c = case(&format!(
        "[flow]\ngrid = 16\nbox_over_dp = 160\n[turbulence]\nre_lambda = 20\n[particle]\ncohesion = \"none\"\n[coupling]\n{coupling}\n",
    ));
    let mut st = stepper(&c, None);
    let grid = *st.fluid.grid();
    let mut fluid = turbulence(&mut st, 0.02, 5);
    let l = grid.l;
    let mut seed = 11;
    let pos: Vec<[f64; 3]> = (0..40)
        .map(|_| {
            [
                l * (0.3 + 0.4 * lcg(&mut seed)),
                l * (0.3 + 0.4 * lcg(&mut seed)),
                l * (0.3 + 0.4 * lcg(&mut seed)),
            ]
        })
        .collect();
    let mut parts = ParticleSet::equal_spheres(pos, 20e-6, 2650.0).unwrap();
    for v in parts.vel.iter_mut() {
        *v = [
            0.05 * (lcg(&mut seed) - 0.5),
            0.05 * (lcg(&mut seed) - 0.5),
            0.05 * (lcg(&mut seed) - 0.5),
        ];
    }
    let mut alpha = vec![1.0; grid.cells()];
    st.volume_fraction(&parts, &mut alpha);
    fluid.alpha = alpha;
    let rho = c.fluid.density;
    for _ in 0..3 {
        let pf0 = fluid_momentum(&fluid, rho);
        let pp0 = parts.momentum();
        let rep = st.step(&mut fluid, &mut parts, true).unwrap();
        let pf1 = fluid_momentum(&fluid, rho);
        let pp1 = parts.momentum();
        let dv = grid.dx().powi(3);
        let fi = st.interphase_source();
        for d in 0..3 {
            let sum_f: f64 = fi[d].iter().sum();
            // forcing (2.3): sum F_t = -sum F_inter (the Q_t term has zero mean)
            let forcing_impulse = -rho * dv * rep.fluid.dt * sum_f;
            let j = rep.particle_impulse[d];
            assert!(j.abs() > 1e-16, "no exchange in component {d}");
            let total = (pf1[d] + pp1[d]) - (pf0[d] + pp0[d]);
            assert!(
                (total - forcing_impulse).abs() <= 1e-10 * forcing_impulse.abs(),
                "component {d}: change {total:e} vs forcing impulse {forcing_impulse:e}"
            );
            // and the particles gained exactly what the mesh source removed
            assert!((pp1[d] - pp0[d] - j).abs() <= 1e-10 * j.abs());
            assert!((forcing_impulse - j).abs() <= 1e-10 * j.abs());
        }
    }
}

/// What a cloud run leaves: the particles' positions and velocities, the fluid's u, the
/// largest frozen region (cells) and whether some particle changed cell within a step.
type Cloud = (Vec<[f64; 3]>, Vec<[f64; 3]>, Vec<f64>, usize, bool);

/// Two cloud runs end in the same particles and fluid, bit for bit.
fn assert_same_bits(a: &Cloud, b: &Cloud) {
    let bits = |a: &[f64]| a.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    let flat = |a: &[[f64; 3]]| bits(&a.concat());
    assert_eq!(flat(&a.0), flat(&b.0), "positions");
    assert_eq!(flat(&a.1), flat(&b.1), "velocities");
    assert_eq!(bits(&a.2), bits(&b.2), "fluid u");
}

/// A free, fast cloud in a turbulent field stepped with the frozen region built `reach_factor`
/// times its start motion ahead: the particles' state and the fluid after `steps` steps, the
/// largest region, and whether some particle changed cell within a step (so that, with no
/// reach, its stencil read faces outside the region).
fn cloud_with_reach(reach_factor: f64, steps: usize) -> Cloud {
    cloud_with(reach_factor, "every_stage", steps)
}

/// [`cloud_with_reach`] with the fluid sampled as `sampling` says (`[coupling] fluid_sampling`).
fn cloud_with(reach_factor: f64, sampling: &str, steps: usize) -> Cloud {
    cloud_with_region(reach_factor, sampling, steps, None)
}

/// [`cloud_with`] with `region_max_cells_per_particle` set (None: the default).
fn cloud_with_region(
    reach_factor: f64,
    sampling: &str,
    steps: usize,
    max_cells: Option<usize>,
) -> Cloud {
    let c = case(&format!(
        "[flow]\ngrid = 16\nbox_over_dp = 160\n[turbulence]\nre_lambda = 20\n[particle]\ncohesion = \"none\"\n[coupling]\nfluid_sampling = \"{sampling}\"\n",
    ));
    let grid = Grid::new(c.grid(), c.box_length()).unwrap();
    let solver = FluidSolver::new(&grid, &fluid_params(&c)).unwrap();
    let mut params = coupling_params(&c);
    params.region_reach_factor = reach_factor;
    if let Some(m) = max_cells {
        params.region_max_cells_per_particle = m;
    }
    let mut st = CoupledStepper::new(params, solver);
    st.set_particle_params(particle_params(&c, 0.0).unwrap());
    let mut fluid = turbulence(&mut st, 0.5, 7);
    let l = grid.l;
    let mut seed = 3;
    let pos: Vec<[f64; 3]> = (0..60)
        .map(|_| std::array::from_fn(|_| l * lcg(&mut seed)))
        .collect();
    let mut parts = ParticleSet::equal_spheres(pos, 20e-6, 2650.0).unwrap();
    for v in parts.vel.iter_mut() {
        *v = std::array::from_fn(|_| 4.0 * (lcg(&mut seed) - 0.5));
    }
    let mut alpha = vec![1.0; grid.cells()];
    st.volume_fraction(&parts, &mut alpha);
    fluid.alpha = alpha;
    let dx = grid.dx();
    let cell = |x: &[f64; 3]| x.map(|q| (q / dx).floor() as i64);
    let (mut largest, mut crossed) = (0, false);
    for _ in 0..steps {
        let before: Vec<[i64; 3]> = parts.pos.iter().map(cell).collect();
        st.step(&mut fluid, &mut parts, true).unwrap();
        largest = largest.max(st.region_cells());
        crossed |= parts
            .pos
            .iter()
            .map(cell)
            .zip(&before)
            .any(|(a, b)| a != *b);
    }
    (parts.pos, parts.vel, fluid.u, largest, crossed)
}

#[test]
fn the_frozen_region_changes_the_cost_not_the_values() {
    // faces outside the region are computed when a stencil reads them, by the same functions
    let r0 = cloud_with_reach(0.0, 40);
    let r2 = cloud_with_reach(2.0, 40);
    let r9 = cloud_with_reach(50.0, 40);
    assert!(
        r0.4,
        "no particle left its cell: the test reads no face outside the region"
    );
    let (cells0, cells2, cells9) = (r0.3, r2.3, r9.3);
    assert!(
        cells0 < cells2 && cells2 < cells9,
        "regions {cells0} < {cells2} < {cells9}"
    );
    assert_same_bits(&r0, &r9);
    assert_same_bits(&r2, &r9);
}

#[test]
fn faces_read_from_the_fluid_state_equal_the_frozen_region() {
    // a dispersed cloud sampled at the step's start: every face read from the fluid state
    // (no region, the default for 60 particles apart in 16^3 cells), or from a region built
    // whatever its size; the same bits
    let read = cloud_with_region(0.0, "step_start", 30, Some(0));
    let default = cloud_with(0.0, "step_start", 30);
    let region = cloud_with_region(0.0, "step_start", 30, Some(usize::MAX));
    assert_eq!(read.3, 0);
    assert_eq!(
        default.3, 0,
        "60 free particles 27 cells each: no region by default"
    );
    assert!(region.3 > 8 * 60, "region of {} cells", region.3);
    assert_same_bits(&read, &region);
    assert_same_bits(&default, &region);
}

#[test]
fn fluid_sampled_at_the_step_start_stays_close_to_every_stage_and_is_not_the_same() {
    // a fast cloud (up to 2 m/s, moving up to a cell per step) in a turbulent field: holding
    // each particle's fluid data over the step moves the velocities by the field's change
    // along a step's path (6 % of what the drag changes in 40 steps here; a particle reading
    // another's data would be off by the whole change)
    let (_, v_every, u_every, cells_every, _) = cloud_with(2.0, "every_stage", 40);
    let (_, v_start, u_start, cells_start, _) =
        cloud_with_region(2.0, "step_start", 40, Some(usize::MAX));
    // the frozen region (a cache), when built, then holds the start stencils only, whatever
    // its reach factor
    assert!(cells_start < cells_every, "{cells_start} vs {cells_every}");
    let (_, v_start0, u_start0, ..) = cloud_with(0.0, "step_start", 40);
    let flat = |a: &[[f64; 3]]| a.concat();
    assert_eq!(flat(&v_start), flat(&v_start0));
    assert_eq!(u_start, u_start0);
    assert_ne!(u_every, u_start, "the fluid felt no difference");
    let (_, v0, ..) = cloud_with(2.0, "every_stage", 0);
    let change = v_every
        .iter()
        .zip(&v0)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    let gap = v_every
        .iter()
        .zip(&v_start)
        .map(|(a, b)| (0..3).map(|c| (a[c] - b[c]).abs()).fold(0.0, f64::max))
        .fold(0.0, f64::max);
    assert!(gap > 0.0, "the sampling changed nothing");
    assert!(
        gap < 0.1 * change,
        "step-start sampling moved a velocity by {gap:e} m/s, the drag's change being {change:e}"
    );
}

#[test]
fn single_particle_relaxes_with_the_stokes_time_constant() {
    // in a uniform stream with Stokes drag the fluid data are the same wherever a particle is,
    // so sampling them at the step's start gives the same velocities
    let every = stokes_relaxation("every_stage");
    let start = stokes_relaxation("step_start");
    assert_eq!(every.len(), start.len());
    for (a, b) in every.iter().zip(&start) {
        // the same to the interpolation weights' round-off
        assert!((a[0] - b[0]).abs() <= 1e-14 * a[0].abs(), "{a:?} vs {b:?}");
    }
}

/// The velocity history of one particle released from rest in a uniform one-way stream with
/// Stokes drag, checked against u0 (1 - exp(-t / tau_p)) at every step.
fn stokes_relaxation(sampling: &str) -> Vec<[f64; 3]> {
    let c = case(&format!(
        "[flow]\ngrid = 16\nbox_over_dp = 160\n[particle]\ncohesion = \"none\"\n[coupling]\ntwo_way = false\ndrag = \"stokes\"\nfluid_sampling = \"{sampling}\"\n",
    ));
    let mut st = stepper(&c, Some(ForcingTarget::None));
    let grid = *st.fluid.grid();
    let mut fluid = FluidState::at_rest(grid);
    let u0 = 0.05;
    fluid.u.iter_mut().for_each(|u| *u = u0);
    let d_p = c.particle.diameter;
    let mut parts = ParticleSet::equal_spheres(
        vec![[grid.l / 3.0, grid.l / 2.0, grid.l / 5.0]],
        d_p,
        2650.0,
    )
    .unwrap();
    let tau_p = response_time(2650.0, d_p, c.fluid.density, c.fluid.kinematic_viscosity);
    let mut checked = 0;
    let mut history = Vec::new();
    while fluid.time < 2.0 * tau_p {
        st.step(&mut fluid, &mut parts, true).unwrap();
        let expect = u0 * (1.0 - (-fluid.time / tau_p).exp());
        let v = parts.vel[0][0];
        assert!(
            (v - expect).abs() < 1e-6 * u0,
            "t = {:e}: v = {v:e}, expected {expect:e}",
            fluid.time
        );
        assert!(parts.vel[0][1].abs() < 1e-15 && parts.vel[0][2].abs() < 1e-15);
        history.push(parts.vel[0]);
        checked += 1;
    }
    assert!(checked > 10);
    // the one-way fluid is untouched
    assert!(fluid.u.iter().all(|u| (u - u0).abs() < 1e-12));
    history
}

/// Slip and (2.20) drag magnitude at the inner (r < R/2) and outer (r > 0.85 R) particles of a held
/// aggregate in a uniform stream after `steps` coupled steps.
fn shielding(two_way: bool, steps: usize) -> (f64, f64, f64, f64) {
    shielding_with(two_way, steps, "")
}

/// [`shielding`] with extra case-file text (tables after `[coupling]`).
fn shielding_with(two_way: bool, steps: usize, extra: &str) -> (f64, f64, f64, f64) {
    let text = format!(
        "[flow]\ngrid = 32\nbox_over_dp = 80\n[particle]\ncohesion = \"none\"\n[coupling]\ntwo_way = {two_way}\n{extra}"
    );
    let c = case(&text);
    let mut st = stepper(&c, Some(ForcingTarget::None));
    let grid = *st.fluid.grid();
    let mut fluid = FluidState::at_rest(grid);
    let u0 = 0.2;
    fluid.u.iter_mut().for_each(|u| *u = u0);
    let d_p = c.particle.diameter;
    let r_agg = 8.0 * d_p;
    let centre = 0.5 * grid.l;
    let mut pos = Vec::new();
    let m = (r_agg / d_p) as i64;
    for k in -m..=m {
        for j in -m..=m {
            for i in -m..=m {
                let x = [i as f64 * d_p, j as f64 * d_p, k as f64 * d_p];
                if (x[0] * x[0] + x[1] * x[1] + x[2] * x[2]).sqrt() <= r_agg - 0.5 * d_p {
                    pos.push([centre + x[0] + 0.1 * d_p, centre + x[1], centre + x[2]]);
                }
            }
        }
    }
    let mut parts = ParticleSet::equal_spheres(pos, d_p, 2650.0).unwrap();
    parts.held.iter_mut().for_each(|h| *h = true);
    if two_way {
        let mut a = vec![1.0; grid.cells()];
        st.volume_fraction(&parts, &mut a);
        fluid.alpha = a;
    }
    let mut dt = 0.0;
    for _ in 0..steps {
        dt = st.step(&mut fluid, &mut parts, false).unwrap().fluid.dt;
    }
    let imp = st.impulses().to_vec();
    let (n, dx) = (grid.n, grid.dx());
    let (mut si, mut so, mut di, mut d_o, mut ni, mut no) = (0.0, 0.0, 0.0, 0.0, 0, 0);
    for (x, j) in parts.pos.iter().zip(&imp) {
        let u = [
            interpolate(&fluid.u, n, dx, Staggering::FaceX, *x),
            interpolate(&fluid.v, n, dx, Staggering::FaceY, *x),
            interpolate(&fluid.w, n, dx, Staggering::FaceZ, *x),
        ];
        let slip = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
        // the drag the particle received over the last step (N)
        let drag = (j[0] * j[0] + j[1] * j[1] + j[2] * j[2]).sqrt() / dt;
        let r =
            ((x[0] - centre).powi(2) + (x[1] - centre).powi(2) + (x[2] - centre).powi(2)).sqrt();
        if r < 0.5 * r_agg {
            si += slip;
            di += drag;
            ni += 1;
        } else if r > 0.85 * r_agg {
            so += slip;
            d_o += drag;
            no += 1;
        }
    }
    assert!(ni > 50 && no > 50, "{ni} inner, {no} outer particles");
    (
        si / ni as f64,
        so / no as f64,
        di / ni as f64,
        d_o / no as f64,
    )
}

#[test]
fn two_way_coupling_shields_the_inside_of_a_held_aggregate() {
    let (si, so, di, d_o) = shielding(true, 30);
    eprintln!("two-way: slip inner {si:e} outer {so:e}; drag inner {di:e} outer {d_o:e}");
    // free stream 0.2 m/s: the inside is nearly at rest, well below the surface
    assert!(si < 0.05 * 0.2, "two-way: inner slip {si:e}");
    assert!(si < 0.5 * so, "two-way: inner slip {si:e} vs outer {so:e}");
    assert!(
        di < 0.3 * d_o,
        "two-way: inner drag {di:e} vs outer {d_o:e}"
    );
    let (si1, so1, di1, do1) = shielding(false, 3);
    eprintln!("one-way: slip inner {si1:e} outer {so1:e}; drag inner {di1:e} outer {do1:e}");
    assert!(
        (si1 / so1 - 1.0).abs() < 0.02,
        "one-way: inner slip {si1:e} vs outer {so1:e}"
    );
    assert!((di1 / do1 - 1.0).abs() < 0.02);
    assert!(
        si < 0.1 * si1 && di < 0.1 * di1,
        "two-way inside vs one-way"
    );
}

#[test]
fn a_one_way_drag_that_reads_the_particles_alpha_drags_the_packed_inside_harder() {
    // one_way_drag_alpha = "filtered": the fluid still ignores the particles (full slip
    // everywhere), but Tenneti's F at the aggregate's filtered solid fraction multiplies the
    // drag, most where the packing is densest (the centre) and far less at the surface, where
    // the filtered alpha is nearer 1.
    let (si, so, di, d_o) = shielding_with(false, 3, "one_way_drag_alpha = \"filtered\"\n");
    let (si1, so1, di1, do1) = shielding(false, 3);
    eprintln!(
        "filtered: slip {si:e} / {so:e}, drag {di:e} / {d_o:e}; unity drag {di1:e} / {do1:e}"
    );
    for (a, b) in [(si, si1), (so, so1)] {
        assert!(
            (a / b - 1.0).abs() < 1e-12,
            "the one-way fluid changed: {a:e} vs {b:e}"
        );
    }
    let (inner, outer) = (di / di1, d_o / do1);
    assert!(inner > 6.0, "inner drag x{inner}");
    assert!(
        outer > 1.5 && outer < 0.5 * inner,
        "outer drag x{outer}, inner x{inner}"
    );
}

#[test]
fn a_hold_without_exchange_leaves_the_stream_through_the_aggregate() {
    // protocol.hold_exchange = false: the held particles only displace the fluid (alpha), so
    // no impulse is exchanged and the fluid at the particles keeps most of the free stream
    // (0.2 m/s; alpha < 1 speeds it up where it must pass the solid).
    let (si, so, di, d_o) = shielding_with(true, 30, "[protocol]\nhold_exchange = false\n");
    eprintln!("no exchange: slip inner {si:e} outer {so:e}; drag inner {di:e} outer {d_o:e}");
    assert_eq!(di, 0.0);
    assert_eq!(d_o, 0.0);
    assert!(
        si > 0.5 * 0.2 && so > 0.5 * 0.2,
        "slip inner {si:e} outer {so:e}"
    );
    let (si2, _, _, _) = shielding(true, 30);
    assert!(si2 < 0.1 * si, "with exchange {si2:e} vs without {si:e}");
}

/// A released dense cube of 10^3 touching particles in a uniform stream: the particles' mean
/// velocity after `steps` coupled steps, the largest relative mismatch over the steps between
/// the particles' momentum gain, the impulse they report and what the mesh source takes from
/// the fluid, and the sub-steps taken.
fn dense_cube_in_a_stream(mean_mode: &str, steps: usize) -> (f64, f64, u64) {
    // soft contacts (k = 0.1 N/m): tau_col / 20 is then above the explicit mean mode's bound
    let c = case(&format!(
        "[flow]\ngrid = 16\nbox_over_dp = 48\n[particle]\ncohesion = \"none\"\nreal_stiffness = 70\n[coupling]\nmean_mode = \"{mean_mode}\"\n"
    ));
    let mut st = stepper(&c, Some(ForcingTarget::None));
    let grid = *st.fluid.grid();
    let mut fluid = FluidState::at_rest(grid);
    let u0 = 0.3;
    fluid.u.iter_mut().for_each(|u| *u = u0);
    let d_p = c.particle.diameter;
    let mut pos = Vec::new();
    for k in 0..10 {
        for j in 0..10 {
            for i in 0..10 {
                let x = [i as f64, j as f64, k as f64].map(|q| 0.4 * grid.l + q * d_p);
                pos.push(x);
            }
        }
    }
    let mut parts = ParticleSet::equal_spheres(pos, d_p, 2650.0).unwrap();
    let mut alpha = vec![1.0; grid.cells()];
    st.volume_fraction(&parts, &mut alpha);
    fluid.alpha = alpha;
    let rho = c.fluid.density;
    let cell = grid.dx().powi(3);
    let mut substeps = 0;
    let mut mismatch = 0.0f64;
    for _ in 0..steps {
        let pp0 = parts.momentum();
        let rep = st.step(&mut fluid, &mut parts, true).unwrap();
        substeps += rep.substeps;
        let gain = parts.momentum()[0] - pp0[0];
        let j = rep.particle_impulse[0];
        let source = -rho * cell * rep.fluid.dt * st.interphase_source()[0].iter().sum::<f64>();
        mismatch = mismatch
            .max(((gain - j) / j).abs())
            .max(((source - j) / j).abs());
    }
    let mean = parts.vel.iter().map(|v| v[0]).sum::<f64>() / parts.len() as f64;
    (mean, mismatch, substeps)
}

#[test]
fn exponential_mean_mode_follows_the_explicit_one_with_fewer_substeps() {
    let steps = 12;
    let (v_exp, drift_exp, n_exp) = dense_cube_in_a_stream("exponential", steps);
    let (v_ref, drift_ref, n_ref) = dense_cube_in_a_stream("explicit", steps);
    // what the particles gain the fluid loses, to round-off, either way
    assert!(
        drift_exp < 1e-10 && drift_ref < 1e-10,
        "{drift_exp:e} {drift_ref:e}"
    );
    // the cube has been dragged part of the way to the stream, and the two integrations of its
    // mean mode agree (the explicit one resolves the coupled rate: with coupled_rate_step = 0.1
    // instead of 1 its mean moves by 2e-4 relative; the exponential one is 7e-4 from that)
    assert!(v_ref > 1e-3 && v_ref < 0.3, "{v_ref}");
    assert!(
        (v_exp - v_ref).abs() < 3e-3 * v_ref,
        "exponential {v_exp} vs explicit {v_ref}"
    );
    // and the exponential one is not held to the coupled rate (108 against 192 sub-steps)
    assert!(
        n_exp * 3 < n_ref * 2,
        "sub-steps: exponential {n_exp}, explicit {n_ref}"
    );
}
