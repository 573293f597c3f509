//! One full G-TAB prediction: groups, closures, regime, time to breakup and breakup rate
//! (paper section 4).

use super::closures::Closures;
use super::coefficients::Coefficients;
use super::error::ModelError;
use super::groups::Groups;
use super::inputs::Case;
use super::rate::{Fragmentation, breakup_rate};
use super::response::{Damping, Oscillator};
use serde::Serialize;

/// The breakup regime (section 4, figure 10), decided by Ad_eta against the two thresholds of
/// [`Coefficients`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Regime {
    /// Ad_eta <= ad_eta_instant: t_br = 0.
    Instantaneous,
    /// ad_eta_instant < Ad_eta <= ad_eta_crit: t_br from the oscillator.
    Delayed,
    /// Ad_eta > ad_eta_crit: no breakup.
    None,
}

impl Regime {
    /// The regime of a turbulent adhesion number.
    #[inline]
    pub fn of(ad_eta: f64, c: &Coefficients) -> Self {
        if ad_eta <= c.ad_eta_instant {
            Regime::Instantaneous
        } else if ad_eta <= c.ad_eta_crit {
            Regime::Delayed
        } else {
            Regime::None
        }
    }

    /// "instantaneous", "delayed" or "none".
    pub fn as_str(&self) -> &'static str {
        match self {
            Regime::Instantaneous => "instantaneous",
            Regime::Delayed => "delayed",
            Regime::None => "none",
        }
    }
}

/// What the oscillator (4.8) says, whatever the regime.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Response {
    /// Damping class.
    pub damping: Damping,
    /// t_d (4.10) (s).
    pub damping_time: f64,
    /// omega^2 (4.12) (1/s^2), negative when over-damped.
    pub omega_sq: f64,
    /// Ad_c (4.11).
    pub ad_c: f64,
    /// max y from rest ((4.13) under-damped, Ad_c otherwise).
    pub max_y: f64,
    /// The oscillator's own first crossing of y = 1 (s), `None` if it never reaches 1.
    pub t_br: Option<f64>,
}

/// A full prediction for one case.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prediction {
    /// The regime.
    pub regime: Regime,
    /// Time to breakup (s): 0 instantaneous, the oscillator's t_br when delayed, `None` for no
    /// breakup (and `None` in the delayed regime in the rare case where the oscillator with the
    /// given coefficients never reaches y = 1; then `criterion_agrees` is false).
    pub t_br: Option<f64>,
    /// t_br/tau_f.
    pub t_br_over_tau_f: Option<f64>,
    /// Breakup rate |dN_c/dt| of (4.15) (1/s); 0 for no breakup.
    pub breakup_rate: f64,
    /// Time of full fragmentation (s), see [`Fragmentation`].
    pub full_fragmentation_time: Option<f64>,
    /// Whether the oscillator's criterion (4.13) (max y > 1) agrees with the regime.
    pub criterion_agrees: bool,
    /// Dimensionless groups and time scales.
    pub groups: Groups,
    /// Closure values.
    pub closures: Closures,
    /// The oscillator's rates.
    pub oscillator: Oscillator,
    /// The oscillator's response.
    pub response: Response,
}

impl Prediction {
    /// Checks that every output is finite (the documented infinities aside: Ad_c and max y
    /// without cohesion, t_d without damping), so that a caller never reads a NaN or an
    /// infinity as an answer. An overflow is blamed on the input of `case` and `c` farthest from
    /// its typical value ([`super::ranges::most_extreme`]).
    pub fn check(&self, case: &Case, c: &Coefficients) -> Result<(), ModelError> {
        let g = &self.groups;
        let cl = &self.closures;
        let o = &self.oscillator;
        let cohesive = o.omega0_sq() > 0.0;
        let mut outputs: Vec<(&'static str, f64)> = vec![
            ("gamma", g.gamma),
            ("ad", g.ad),
            ("ad_eta", g.ad_eta),
            ("re_d", g.re_d),
            ("re_lambda", g.re_lambda),
            ("lambda", g.lambda),
            ("tau_p", g.tau_p),
            ("tau_f", g.tau_f),
            ("dp_over_eta", g.dp_over_eta),
            ("d_over_eta", g.d_over_eta),
            ("granular_temperature", cl.granular_temperature),
            ("radial_distribution", cl.radial_distribution),
            ("solids_pressure", cl.solids_pressure),
            ("vdw_force", cl.vdw_force),
            ("bond", cl.bond),
            ("solids_viscosity", cl.solids_viscosity),
            ("forcing", o.forcing()),
            ("omega0_sq", o.omega0_sq()),
            ("sigma", o.sigma()),
            ("omega_sq", self.response.omega_sq),
            ("breakup_rate", self.breakup_rate),
        ];
        outputs.extend(g.tabor.map(|t| ("tabor", t)));
        outputs.extend(self.t_br.map(|t| ("t_br", t)));
        outputs.extend(self.t_br_over_tau_f.map(|t| ("t_br_over_tau_f", t)));
        outputs.extend(self.response.t_br.map(|t| ("model_t_br", t)));
        outputs.extend(
            self.full_fragmentation_time
                .map(|t| ("full_fragmentation_time", t)),
        );
        if cohesive {
            outputs.push(("ad_c", self.response.ad_c));
            outputs.push(("max_y", self.response.max_y));
        }
        if o.sigma() > 0.0 {
            outputs.push(("damping_time", self.response.damping_time));
        }
        let Some(&(output, value)) = outputs.iter().find(|(_, v)| !v.is_finite()) else {
            return Ok(());
        };
        let (field, input) = super::ranges::most_extreme(&inputs_of(case, c))
            .unwrap_or(("particle.diameter", case.particle().diameter));
        Err(ModelError::NonFinite {
            output,
            value,
            field,
            input,
        })
    }

    /// The deagglomeration history N_c(t) under constant turbulence.
    pub fn fragmentation(&self, n0: f64) -> Fragmentation {
        Fragmentation {
            n0,
            t_br: if self.breakup_rate > 0.0 || self.regime != Regime::None {
                self.t_br
            } else {
                None
            },
            rate: self.breakup_rate,
        }
    }
}

/// Every input of a prediction by its key, the yardstick of [`Prediction::check`].
fn inputs_of(case: &Case, c: &Coefficients) -> Vec<(&'static str, f64)> {
    let p = case.particle();
    let t = case.turbulence();
    let o = case.options();
    let mut v = vec![
        ("particle.diameter", p.diameter),
        ("particle.density", p.density),
        ("particle.hamaker", p.hamaker),
        ("particle.restitution", p.restitution),
        ("aggregate.diameter", case.aggregate_diameter()),
        ("aggregate.solid_fraction", case.solid_fraction()),
        ("aggregate.max_solid_fraction", case.max_solid_fraction()),
        ("aggregate.particles", case.particles()),
        ("fluid.density", case.fluid().density),
        (
            "fluid.kinematic_viscosity",
            case.fluid().kinematic_viscosity,
        ),
        ("turbulence.u_rms", t.u_rms),
        ("turbulence.eta", t.eta),
        ("options.surface_energy_distance", o.surface_energy_distance),
        ("options.saturation_distance", o.saturation_distance),
        ("coefficients.c_f", c.c_f),
        ("coefficients.c_k", c.c_k),
        ("coefficients.c_d", c.c_d),
        ("coefficients.c_b", c.c_b),
        ("coefficients.c_theta", c.c_theta),
        ("coefficients.rate_constant", c.rate_constant),
    ];
    v.extend(p.youngs_modulus.map(|e| ("particle.youngs_modulus", e)));
    v
}

/// [`predict`] with its outputs checked ([`Prediction::check`]): the call for answers that
/// leave the program (files, the CLI, the C ABI).
pub fn try_predict(case: &Case, c: &Coefficients) -> Result<Prediction, ModelError> {
    let p = predict(case, c);
    p.check(case, c)?;
    Ok(p)
}

/// The oscillator (4.8) of a case: forcing (4.2)/(C_b eta), stiffness (4.3), damping (4.4),
/// (4.10).
#[inline]
pub fn oscillator(case: &Case, c: &Coefficients, g: &Groups, cl: &Closures) -> Oscillator {
    let p = case.particle();
    let t = case.turbulence();
    let rho_p = p.density;
    let eta2 = t.eta * t.eta;
    // sigma = (C_d/2) mu_p/(rho_p eta^2): mu_p ends the longest chain of a prediction, so it
    // is multiplied by a factor computed beside it rather than divided.
    let damping_per_viscosity = 0.5 * c.c_d / (rho_p * eta2);
    Oscillator::new(
        c.c_f / c.c_b * case.fluid().density / rho_p * t.u_rms * t.u_rms / eta2,
        c.c_k * g.gamma / (rho_p * eta2 * t.eta),
        cl.solids_viscosity * damping_per_viscosity,
    )
}

/// One full prediction: groups, closures (4.5)-(4.6), the oscillator (4.8)-(4.14), the
/// regime and the breakup rate (4.15).
///
/// Unchecked, for inner loops (the calibrator's loss): a [`Case`] exists only validated, and
/// inside the table of input ranges ([`super::ranges::INPUTS`]) with coefficients that pass
/// [`Coefficients::validate`] every output is finite (the property tests draw the whole table
/// and its corners). Coefficients set by hand outside their ranges can overflow: answers that
/// leave the program go through [`try_predict`].
pub fn predict(case: &Case, c: &Coefficients) -> Prediction {
    let g = Groups::new(case);
    let cl = Closures::new(case, c);
    let osc = oscillator(case, c, &g, &cl);
    let cohesive = osc.omega0_sq() > 0.0;
    let model_t_br = if cohesive {
        osc.breakup_time()
    } else {
        // Without cohesion nothing holds the aggregate together.
        Some(0.0)
    };
    let max_y = if cohesive { osc.max_y() } else { f64::INFINITY };
    let regime = Regime::of(g.ad_eta, c);
    let t_br = match regime {
        Regime::Instantaneous => Some(0.0),
        Regime::Delayed => model_t_br,
        Regime::None => None,
    };
    let rate = breakup_rate(c.rate_constant, g.re_d, g.tau_p, g.ad_eta, c.ad_eta_crit);
    let frag = Fragmentation {
        n0: case.particles(),
        t_br,
        rate,
    };
    Prediction {
        regime,
        t_br,
        t_br_over_tau_f: t_br.map(|t| t / g.tau_f),
        breakup_rate: if t_br.is_some() { rate } else { 0.0 },
        full_fragmentation_time: frag.full_fragmentation_time(),
        criterion_agrees: (max_y > 1.0) == (regime != Regime::None),
        groups: g,
        closures: cl,
        oscillator: osc,
        response: Response {
            damping: osc.damping(),
            damping_time: osc.damping_time(),
            omega_sq: osc.omega_sq(),
            ad_c: if cohesive { osc.ad_c() } else { f64::INFINITY },
            max_y,
            t_br: model_t_br,
        },
    }
}
