//! The time-marching parcel API for host codes whose parcels see changing turbulence.
//!
//! The host owns a small [`ParcelState`] per parcel (as OpenFOAM's TAB keeps y and dy/dt on the
//! parcel) and advances it over each host step with the local turbulence. Over one step the
//! oscillator's coefficients are frozen and the state is advanced exactly (the closed-form
//! solution of [`super::response`]), so any step size is stable and exact; the instant inside the
//! step at which y reaches 1 is found exactly, and from then on N_c falls at the rate (4.15) of
//! the local turbulence. With constant turbulence this reproduces [`super::predict()`]'s t_br and
//! fragmentation history for any dt.

use super::closures::Closures;
use super::coefficients::Coefficients;
use super::error::ModelError;
use super::groups::Groups;
use super::inputs::Case;
use super::predict::{Regime, oscillator};
use super::rate::breakup_rate;
use serde::{Deserialize, Serialize};

/// The per-parcel state a host stores.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ParcelState {
    /// Distortion y = x/(C_b eta) (4.7).
    pub y: f64,
    /// dy/dt (1/s).
    pub dydt: f64,
    /// Time since release (s).
    pub age: f64,
    /// Particles still in the aggregate, N_c.
    pub n_c: f64,
    /// Whether breakup has started.
    pub broken: bool,
    /// Age at which breakup started (s), NaN before.
    pub breakup_age: f64,
}

/// What happened during one step.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ParcelStep {
    /// The regime of the local turbulence during the step.
    pub regime: Regime,
    /// Time into the step at which breakup started (s), if it started in this step.
    pub breakup_in_step: Option<f64>,
    /// Particles released during the step (N_c before minus after).
    pub released: f64,
    /// The local breakup rate (4.15) (1/s).
    pub breakup_rate: f64,
}

impl ParcelState {
    /// A freshly released aggregate of `case` (at rest, N_c = N_0).
    pub fn new(case: &Case) -> Self {
        ParcelState {
            y: 0.0,
            dydt: 0.0,
            age: 0.0,
            n_c: case.particles(),
            broken: false,
            breakup_age: f64::NAN,
        }
    }

    /// Whether the aggregate is fully fragmented (N_c = 1).
    pub fn fragmented(&self) -> bool {
        self.n_c <= 1.0
    }

    /// Checks a state as a host stored it: finite y and dy/dt, finite n_c >= 0 and age >= 0,
    /// and a breakup age that is NaN (not broken) or a finite time >= 0. A NaN parcel would
    /// never break, so such a state is refused rather than advanced.
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |field: &'static str, value: f64, allowed: &str| ModelError::OutOfRange {
            field,
            value,
            allowed: allowed.into(),
        };
        if !self.y.is_finite() {
            return Err(bad("parcel.y", self.y, "a finite number"));
        }
        if !self.dydt.is_finite() {
            return Err(bad("parcel.dydt", self.dydt, "a finite number (1/s)"));
        }
        if !(self.n_c.is_finite() && self.n_c >= 0.0) {
            return Err(bad("parcel.n_c", self.n_c, "a finite number >= 0"));
        }
        if !(self.age.is_finite() && self.age >= 0.0) {
            return Err(bad("parcel.age", self.age, "a finite number >= 0 s"));
        }
        let b = self.breakup_age;
        if !(b.is_nan() || (b.is_finite() && b >= 0.0)) {
            return Err(bad(
                "parcel.breakup_age",
                b,
                "NaN before breakup, else a finite number >= 0 s",
            ));
        }
        Ok(())
    }

    /// [`Self::advance`], checked: the coefficients, `dt` (finite, >= 0) and the state are
    /// validated on entry, and a step whose new state or outputs would not be finite is refused
    /// with the state left as it was. The call for states that come from outside (a host's
    /// storage, the C ABI).
    pub fn try_advance(
        &mut self,
        case: &Case,
        c: &Coefficients,
        dt: f64,
    ) -> Result<ParcelStep, ModelError> {
        c.validate()?;
        if !(dt.is_finite() && dt >= 0.0) {
            return Err(ModelError::OutOfRange {
                field: "dt",
                value: dt,
                allowed: "a finite number >= 0 s".into(),
            });
        }
        self.validate()?;
        let mut next = *self;
        let step = next.advance(case, c, dt);
        let overflow = |e: ModelError| ModelError::Inconsistent {
            field: "dt",
            value: dt,
            reason: format!(
                "the step from age = {:e} s overflows ({e}); the parcel is left as it was",
                self.age
            ),
        };
        next.validate().map_err(overflow)?;
        for (field, v) in [
            ("step.released", step.released),
            ("step.breakup_rate", step.breakup_rate),
        ] {
            if !v.is_finite() {
                return Err(overflow(ModelError::OutOfRange {
                    field,
                    value: v,
                    allowed: "a finite number".into(),
                }));
            }
        }
        *self = next;
        Ok(step)
    }

    /// Advances the parcel by `dt` (s, >= 0) in the local conditions `case` (its turbulence is
    /// the parcel's local turbulence over the step). For a state from [`Self::new`] and earlier
    /// steps, validated coefficients and finite steps inside the range of the age, the new state
    /// is finite (the property tests draw the whole table of input ranges); a state from
    /// elsewhere goes through [`Self::try_advance`].
    pub fn advance(&mut self, case: &Case, c: &Coefficients, dt: f64) -> ParcelStep {
        let dt = if dt.is_finite() && dt > 0.0 { dt } else { 0.0 };
        let g = Groups::new(case);
        let regime = Regime::of(g.ad_eta, c);
        let rate = breakup_rate(c.rate_constant, g.re_d, g.tau_p, g.ad_eta, c.ad_eta_crit);
        let mut breakup_in_step = None;
        let mut fragmenting_time = 0.0;
        if self.broken {
            fragmenting_time = dt;
        } else {
            let cl = Closures::new(case, c);
            let osc = oscillator(case, c, &g, &cl);
            let crossing = match regime {
                Regime::Instantaneous => Some(0.0),
                Regime::Delayed if osc.omega0_sq() > 0.0 => {
                    osc.first_crossing(self.y, self.dydt, dt)
                }
                _ => None,
            };
            match crossing {
                Some(ts) => {
                    let (y, v) = if ts > 0.0 {
                        osc.evolve(self.y, self.dydt, ts)
                    } else {
                        (self.y, self.dydt)
                    };
                    self.y = y.max(1.0);
                    self.dydt = v;
                    self.broken = true;
                    self.breakup_age = self.age + ts;
                    breakup_in_step = Some(ts);
                    fragmenting_time = dt - ts;
                }
                None if osc.omega0_sq() > 0.0 && dt > 0.0 => {
                    let (y, v) = osc.evolve(self.y, self.dydt, dt);
                    self.y = y;
                    self.dydt = v;
                }
                None => {}
            }
        }
        let before = self.n_c;
        if self.broken && fragmenting_time > 0.0 {
            self.n_c = (self.n_c - rate * fragmenting_time).max(1.0_f64.min(self.n_c));
        }
        self.age += dt;
        ParcelStep {
            regime,
            breakup_in_step,
            released: before - self.n_c,
            breakup_rate: rate,
        }
    }
}
