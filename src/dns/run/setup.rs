//! Set-up of a coupled run from its case: the fluid, particle and coupling parameters, the
//! aggregate (loaded or packed, centred, held) and the initial state (saved or random flow,
//! alpha of the held aggregate).

use super::case::{Case, FlowForcing, hamaker_from_adhesion};
use super::io_err;
use super::state::{CoupledState, MeasureUsed, Phase, RunRecord};
use crate::dns::coupling::{CoupledStepper, CouplingError, CouplingParams};
use crate::dns::dem::packing::{Aggregate, PackParams, pack};
use crate::dns::dem::{DemParams, ParticleSet};
use crate::dns::fluid::{FluidParams, FluidState, ForcingParams, ForcingTarget};
use crate::util::progress::Progress;

/// The fluid parameters of a case.
pub fn fluid_params(case: &Case) -> FluidParams {
    FluidParams {
        nu: case.fluid.kinematic_viscosity,
        rho: case.fluid.density,
        cfl: case.flow.cfl,
        cfl_measure: case.flow.cfl_measure,
        forcing: ForcingParams {
            target: match case.turbulence.forcing {
                FlowForcing::ReLambda => ForcingTarget::ReLambda(case.re_lambda()),
                FlowForcing::Epsilon => {
                    ForcingTarget::Dissipation(case.turbulence.epsilon.unwrap_or(0.0))
                }
                FlowForcing::None => ForcingTarget::None,
            },
            ..ForcingParams::default()
        },
        ..FluidParams::default()
    }
}

/// The coupling choices of a case for its [`CoupledStepper`].
pub fn coupling_params(case: &Case) -> CouplingParams {
    let c = &case.coupling;
    CouplingParams {
        two_way: c.two_way,
        filter_width: c.filter_width_over_dp * case.particle.diameter,
        filter_kernel: c.filter_kernel,
        interphase_scheme: c.interphase_scheme,
        drag: c.drag,
        one_way_drag_alpha: c.one_way_drag_alpha,
        resolved_stress: c.resolved_stress,
        fluid_torque: c.fluid_torque,
        particle_cfl: c.particle_cfl,
        coupled_rate_step: c.coupled_rate_step,
        mean_mode: c.mean_mode,
        fluid_force_every: c.fluid_force_every,
        fluid_sampling: c.fluid_sampling,
        hold_exchange: case.protocol.hold_exchange,
        balance_lambda: c.balance_lambda,
        region_reach_factor: crate::dns::coupling::region::REACH_FACTOR,
        region_max_cells_per_particle: crate::dns::coupling::step::ON_READ_CELLS_PER_PARTICLE,
    }
}

/// The DEM parameters of a case with Hamaker constant `hamaker` (J).
pub fn particle_params(case: &Case, hamaker: f64) -> Result<DemParams, CouplingError> {
    Ok(case.particle.dem_params(hamaker)?)
}

/// The aggregate a case loads (its file or a built-in one), checked ([`Aggregate::check`]) and
/// against the case: `aggregate.n_p`, when given, must be its number of particles and
/// `particle.diameter` its d_p (an error names both). None when the case packs one (a
/// built-in "auto" of another d_p is packed too).
pub fn load_aggregate(case: &Case) -> Result<Option<Aggregate>, CouplingError> {
    let p = &case.particle;
    let a = &case.aggregate;
    let (agg, name) = match (&a.file, a.builtin_text()) {
        (Some(path), _) => (
            Aggregate::load(path, p.diameter, p.density)?,
            path.display().to_string(),
        ),
        (None, Some(text)) => {
            let name = format!(
                "built-in aggregate {}",
                a.builtin.as_deref().unwrap_or_default()
            );
            let agg = serde_json::from_str::<Aggregate>(text).map_err(|e| CouplingError::Io {
                path: name.clone(),
                msg: e.to_string(),
            })?;
            if a.builtin.as_deref() == Some("auto") && (agg.d_p / p.diameter - 1.0).abs() > 1e-9 {
                return Ok(None);
            }
            (agg, name)
        }
        (None, None) => return Ok(None),
    };
    let mismatch = |msg: String| CouplingError::Io {
        path: name.clone(),
        msg,
    };
    if (agg.d_p / p.diameter - 1.0).abs() > 1e-9 {
        return Err(mismatch(format!(
            "its particles have d_p = {:e} m but the case has particle.diameter = {:e} m",
            agg.d_p, p.diameter
        )));
    }
    if let Some(n) = a.n_p
        && n != agg.len()
    {
        return Err(mismatch(format!(
            "it holds {} particles but the case has aggregate.n_p = {n}",
            agg.len()
        )));
    }
    agg.check(
        &name,
        a.require_connected.then_some(case.diagnostics.link_over_dp),
    )?;
    agg.check_default_count(&name, a.n_p, a.particles(), a.diameter_over_dp)?;
    Ok(Some(agg))
}

fn pack_with_phase(
    params: &PackParams,
    progress: &mut dyn Progress,
) -> Result<Aggregate, crate::dns::dem::DemError> {
    progress.phase("packing", 0.0, "s simulated");
    pack(params, progress)
}

/// The aggregate of a case: loaded or packed (cohesion `pack_hamaker` while packing), with its
/// centre of mass moved to the box centre and all particles held.
pub fn make_aggregate(
    case: &Case,
    pack_hamaker: f64,
    progress: &mut dyn Progress,
) -> Result<ParticleSet, CouplingError> {
    let p = &case.particle;
    let agg = match load_aggregate(case)? {
        Some(agg) => agg,
        None => pack_with_phase(
            &PackParams {
                n_p: case.aggregate.particles(),
                d_p: p.diameter,
                rho_p: p.density,
                hamaker: pack_hamaker,
                seed: case.aggregate.seed,
                ..PackParams::default()
            },
            progress,
        )?,
    };
    let mut set = agg.to_particles()?;
    let n = set.len() as f64;
    let mut c = [0.0; 3];
    for x in &set.pos {
        for d in 0..3 {
            c[d] += x[d] / n;
        }
    }
    let half = 0.5 * case.box_length();
    for x in set.pos.iter_mut() {
        for d in 0..3 {
            x[d] += half - c[d];
        }
    }
    set.vel.iter_mut().for_each(|v| *v = [0.0; 3]);
    set.omega.iter_mut().for_each(|v| *v = [0.0; 3]);
    set.held.iter_mut().for_each(|h| *h = true);
    Ok(set)
}

/// A new run: the flow (saved field or random), the aggregate, alpha of the held aggregate.
pub fn initial_state(
    case: &Case,
    stepper: &mut CoupledStepper,
    progress: &mut dyn Progress,
) -> Result<CoupledState, CouplingError> {
    let grid = *stepper.fluid.grid();
    let (mut fluid, from_field) = match &case.turbulence.field {
        Some(path) => {
            let f = FluidState::load(path)?;
            if f.grid.n != grid.n || (f.grid.l - grid.l).abs() > 1e-12 * grid.l {
                return Err(io_err(
                    path,
                    format!(
                        "turbulence field has N = {}, L = {} m; the case needs N = {}, L = {} m",
                        f.grid.n, f.grid.l, grid.n, grid.l
                    ),
                ));
            }
            (f, true)
        }
        None => (
            crate::dns::fluid::spinup::initial_state(&mut stepper.fluid, case.turbulence.seed, 2.0),
            false,
        ),
    };
    // cohesion while packing: the case's A, or the estimate from Ad with the expected u_rms
    let pack_hamaker = match (case.particle.hamaker, case.particle.adhesion_number) {
        (Some(a), _) => a,
        (None, Some(ad)) => {
            let (k, _) =
                crate::dns::fluid::spinup::stationary_estimate(&grid, stepper.fluid.params());
            hamaker_from_adhesion(
                ad,
                case.particle.density,
                (2.0 * k / 3.0).sqrt(),
                case.particle.diameter,
            )
        }
        (None, None) => 0.0,
    }
    .max(1e-22);
    let particles = make_aggregate(case, pack_hamaker, progress)?;
    if case.coupling.two_way {
        let mut a = vec![1.0; grid.cells()];
        stepper.volume_fraction(&particles, &mut a);
        fluid.alpha = a;
    }
    Ok(CoupledState {
        record: RunRecord {
            phase: Phase::Hold,
            hold_start: fluid.time,
            release_time: f64::NAN,
            hamaker: f64::NAN,
            tau_f0: f64::NAN,
            measure: MeasureUsed::Cluster,
            samples: Vec::new(),
            steps: 0,
            substeps: 0,
            wall: [0.0; 4],
            from_field,
            checkpoints: 0,
        },
        fluid,
        particles,
    })
}

/// The Hamaker constant at release from the case and the measured u_rms.
pub fn release_hamaker(case: &Case, u_rms: f64) -> f64 {
    case.particle.release_hamaker(u_rms)
}
