//! The one validation pass of a case file ([`Case::validate`]): every value checked before any
//! work, table by table, the first error naming the key, its value and the allowed range. The
//! particle table's DEM parameters are checked by their owners (the contact model and each
//! cohesion law's own file, `dem::cohesion`); d_p, rho_p and A by the model's ranges.

use super::case::{BUILTIN_AGGREGATES, Case, CaseError, FlowForcing, particle_key};
use crate::dns::coupling::{BalanceLambda, MeanMode};
use crate::dns::dem::{Cohesion, DemError};

impl Case {
    /// Checks every value; the error names the key, its value and the allowed range.
    pub fn validate(&self) -> Result<(), CaseError> {
        flow(self)?;
        fluid(self)?;
        turbulence(self)?;
        particle(self)?;
        aggregate(self)?;
        coupling(self)?;
        protocol(self)?;
        diagnostics(self)?;
        output(self)
    }
}

/// `v` finite and `ok`, else the error naming `key`, `v` and `allowed`.
fn check(key: &'static str, v: f64, ok: bool, allowed: &'static str) -> Result<(), CaseError> {
    if v.is_finite() && ok {
        Ok(())
    } else {
        Err(CaseError::Invalid {
            key,
            value: crate::model::ranges::fmt_bound(v),
            allowed: allowed.into(),
        })
    }
}

/// `v` within the model's range of the same key (d_p, rho_p, A).
fn model_range(key: &'static str, v: f64) -> Result<(), CaseError> {
    let r = crate::model::ranges::range(key);
    if r.contains(v) {
        Ok(())
    } else {
        Err(CaseError::Invalid {
            key,
            value: crate::model::ranges::fmt_bound(v),
            allowed: r.describe().into(),
        })
    }
}

/// `[flow]` and the grid of the preset.
fn flow(case: &Case) -> Result<(), CaseError> {
    let n = case.grid();
    check(
        "flow.grid",
        n as f64,
        (8..=512).contains(&n),
        "8 <= N <= 512",
    )?;
    let f = &case.flow;
    check(
        "flow.box_over_dp",
        f.box_over_dp,
        f.box_over_dp >= 20.0,
        ">= 20",
    )?;
    check("flow.cfl", f.cfl, f.cfl > 0.0 && f.cfl <= 1.0, "(0, 1]")
}

/// `[fluid]`: the gas.
fn fluid(case: &Case) -> Result<(), CaseError> {
    let f = &case.fluid;
    check(
        "fluid.kinematic_viscosity",
        f.kinematic_viscosity,
        f.kinematic_viscosity > 0.0,
        "> 0 m^2/s",
    )?;
    check("fluid.density", f.density, f.density > 0.0, "> 0 kg/m^3")
}

/// `[turbulence]`: the target of the forcing (one quantity held).
fn turbulence(case: &Case) -> Result<(), CaseError> {
    let re = case.re_lambda();
    check(
        "turbulence.re_lambda",
        re,
        re > 0.0 && re <= 1000.0,
        "0 < Re_lambda <= 1000",
    )?;
    let t = &case.turbulence;
    match (t.forcing, t.epsilon) {
        (FlowForcing::Epsilon, Some(e)) => check("turbulence.epsilon", e, e > 0.0, "> 0 m^2/s^3"),
        (FlowForcing::Epsilon, None) => Err(CaseError::Invalid {
            key: "turbulence.epsilon",
            value: "missing".into(),
            allowed: "a dissipation rate > 0 m^2/s^3 (required by forcing = \"epsilon\")".into(),
        }),
        (_, Some(e)) => Err(CaseError::Invalid {
            key: "turbulence.epsilon",
            value: crate::model::ranges::fmt_bound(e),
            allowed: "only with forcing = \"epsilon\" (the forcing holds one quantity)".into(),
        }),
        (_, None) => Ok(()),
    }
}

/// `[particle]`: d_p, rho_p, the collision resolution, the cohesion's strength and the DEM
/// parameters of the table.
fn particle(case: &Case) -> Result<(), CaseError> {
    let p = &case.particle;
    // d_p, rho_p and A: the model's ranges of the same keys.
    model_range("particle.diameter", p.diameter)?;
    model_range("particle.density", p.density)?;
    check(
        "particle.collision_steps",
        p.collision_steps,
        p.collision_steps >= 5.0,
        ">= 5",
    )?;
    let jkr_gamma = p.cohesion == Cohesion::Jkr && p.surface_energy.is_some();
    match (p.hamaker, p.adhesion_number, p.cohesion) {
        (Some(_), Some(_), _) => {
            return Err(CaseError::Invalid {
                key: "particle.hamaker",
                value: "given together with particle.adhesion_number".into(),
                allowed: "one of `hamaker` or `adhesion_number`".into(),
            });
        }
        // 0 is no cohesion.
        (Some(a), None, _) => model_range("particle.hamaker", a)?,
        (None, Some(ad), _) => check(
            "particle.adhesion_number",
            ad,
            (0.0..=1e4).contains(&ad),
            "0 <= Ad <= 1e4",
        )?,
        (None, None, Cohesion::None) => {}
        (None, None, _) if jkr_gamma => {}
        (None, None, _) => {
            return Err(CaseError::Invalid {
                key: "particle.adhesion_number",
                value: "missing".into(),
                allowed: "`hamaker` (J) or `adhesion_number` (or `surface_energy` for \
                          cohesion = \"jkr\"), unless cohesion = \"none\""
                    .into(),
            });
        }
    }
    // The DEM parameters of the table, each checked by its owner (the contact model and the
    // cohesion law's own file). A from Ad is known only at release: a valid stand-in checks
    // the other keys now.
    let a = match p.hamaker {
        Some(a) if a > 0.0 => a,
        _ => 1e-20,
    };
    p.dem_params(a).map_err(|e| match e {
        DemError::InvalidParameter {
            name,
            value,
            allowed,
        } => CaseError::Invalid {
            key: particle_key(name),
            value: crate::model::ranges::fmt_bound(value),
            allowed: allowed.into(),
        },
        e => CaseError::Invalid {
            key: "particle",
            value: e.to_string(),
            allowed: "a valid particle table".into(),
        },
    })?;
    Ok(())
}

/// `[aggregate]`: its size against the box, N_p and the built-in name.
fn aggregate(case: &Case) -> Result<(), CaseError> {
    let a = &case.aggregate;
    check(
        "aggregate.diameter_over_dp",
        a.diameter_over_dp,
        a.diameter_over_dp >= 1.0 && a.diameter_over_dp <= 0.4 * case.flow.box_over_dp,
        "1 <= D/d_p <= 0.4 L/d_p",
    )?;
    if let Some(np) = a.n_p {
        check(
            "aggregate.n_p",
            np as f64,
            (1..=1_000_000).contains(&np),
            "1 <= N_p <= 1e6",
        )?;
    }
    if let Some(b) = &a.builtin
        && b != "auto"
        && !BUILTIN_AGGREGATES.iter().any(|(name, _)| name == b)
    {
        return Err(CaseError::Invalid {
            key: "aggregate.builtin",
            value: crate::model::error::clip(b, 200).into_owned(),
            allowed: "\"d10_n682\", \"d20_n5484\" or \"auto\"".into(),
        });
    }
    Ok(())
}

/// `[coupling]`.
fn coupling(case: &Case) -> Result<(), CaseError> {
    let c = &case.coupling;
    check(
        "coupling.filter_width_over_dp",
        c.filter_width_over_dp,
        c.filter_width_over_dp >= 0.0 && c.filter_width_over_dp <= 100.0,
        "0 <= delta_f/d_p <= 100",
    )?;
    check(
        "coupling.particle_cfl",
        c.particle_cfl,
        c.particle_cfl > 0.0 && c.particle_cfl <= 1.0,
        "(0, 1]",
    )?;
    check(
        "coupling.coupled_rate_step",
        c.coupled_rate_step,
        c.coupled_rate_step > 0.0 && c.coupled_rate_step < 2.0,
        "(0, 2): Heun's method is unstable beyond 2",
    )?;
    check(
        "coupling.fluid_force_every",
        f64::from(c.fluid_force_every),
        (1..=1000).contains(&c.fluid_force_every),
        "an integer from 1 to 1000 (DEM sub-steps per fluid-force evaluation)",
    )?;
    // held over several sub-steps, the explicit mean mode's coupled drag is unstable in a
    // dense region (its rate resolved by one sub-step, not by a group of them)
    if c.fluid_force_every > 1 && c.two_way && c.mean_mode == MeanMode::Explicit {
        return Err(CaseError::Invalid {
            key: "coupling.fluid_force_every",
            value: c.fluid_force_every.to_string(),
            allowed: "1 with coupling.mean_mode = \"explicit\" in two-way coupling (a held \
                      coupled drag is unstable); more needs mean_mode = \"exponential\""
                .into(),
        });
    }
    // the explicit mean mode's sub-step bound reads the filtered Lambda at the particle; the
    // stencil mass's ratio is up to ~4x larger, so its coupled rate would go unresolved
    if c.balance_lambda == BalanceLambda::StencilMass
        && c.two_way
        && c.mean_mode == MeanMode::Explicit
    {
        return Err(CaseError::Invalid {
            key: "coupling.balance_lambda",
            value: "stencil_mass".into(),
            allowed: "\"filtered\" with coupling.mean_mode = \"explicit\" in two-way coupling \
                      (its sub-step bound reads the filtered ratio); \"stencil_mass\" needs \
                      mean_mode = \"exponential\""
                .into(),
        });
    }
    Ok(())
}

/// `[protocol]`.
fn protocol(case: &Case) -> Result<(), CaseError> {
    let r = &case.protocol;
    check(
        "protocol.hold_eddy_times",
        r.hold_eddy_times,
        r.hold_eddy_times >= 0.0,
        ">= 0",
    )?;
    check(
        "protocol.hold_eddy_times_from_field",
        r.hold_eddy_times_from_field,
        r.hold_eddy_times_from_field >= 0.0,
        ">= 0",
    )?;
    check(
        "protocol.release_tolerance",
        r.release_tolerance,
        r.release_tolerance > 0.0,
        "> 0",
    )?;
    check(
        "protocol.release_max_eddy_times",
        r.release_max_eddy_times,
        r.release_max_eddy_times >= 0.0,
        ">= 0",
    )?;
    check("protocol.end_tau_f", r.end_tau_f, r.end_tau_f > 0.0, "> 0")?;
    check(
        "protocol.stop_fraction",
        r.stop_fraction,
        (0.0..1.0).contains(&r.stop_fraction),
        "[0, 1)",
    )
}

/// `[diagnostics]` and `[diagnostics.outcome]`.
fn diagnostics(case: &Case) -> Result<(), CaseError> {
    let d = &case.diagnostics;
    check(
        "diagnostics.alpha_threshold",
        d.alpha_threshold,
        d.alpha_threshold > 0.0 && d.alpha_threshold < 1.0,
        "(0, 1)",
    )?;
    check(
        "diagnostics.link_over_dp",
        d.link_over_dp,
        d.link_over_dp >= 1.0 && d.link_over_dp <= 3.0,
        "[1, 3]",
    )?;
    check(
        "diagnostics.shell_width_over_dp",
        d.shell_width_over_dp,
        d.shell_width_over_dp > 0.0 && d.shell_width_over_dp <= 100.0,
        "(0, 100]",
    )?;
    check(
        "diagnostics.surface_depth_over_dp",
        d.surface_depth_over_dp,
        d.surface_depth_over_dp > 0.0 && d.surface_depth_over_dp <= 100.0,
        "(0, 100]",
    )?;
    let o = &d.outcome;
    check(
        "diagnostics.outcome.breakup_fraction",
        o.breakup_fraction,
        (0.0..1.0).contains(&o.breakup_fraction),
        "[0, 1)",
    )?;
    check(
        "diagnostics.outcome.instantaneous_tau_f",
        o.instantaneous_tau_f,
        o.instantaneous_tau_f >= 0.0,
        ">= 0",
    )?;
    check(
        "diagnostics.outcome.fit_end_fraction",
        o.fit_end_fraction,
        (0.0..1.0).contains(&o.fit_end_fraction),
        "[0, 1)",
    )?;
    check(
        "diagnostics.outcome.no_breakup_tau_f",
        o.no_breakup_tau_f,
        o.no_breakup_tau_f > 0.0,
        "> 0",
    )
}

/// `[output]`.
fn output(case: &Case) -> Result<(), CaseError> {
    if let Some(e) = case.output.vtk_every_tau_f {
        check(
            "output.vtk_every_tau_f",
            e,
            e >= 0.0,
            ">= 0 (0 = no VTK frames)",
        )?;
    }
    check(
        "output.checkpoint_every",
        case.output.checkpoint_every as f64,
        case.output.checkpoint_every >= 1,
        ">= 1",
    )
}
