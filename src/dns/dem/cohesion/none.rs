//! No cohesion: the spring-dashpot contact (2.8)-(2.9) and friction (2.11) only.

use super::{CohesionLaw, Normal, NormalContact, SetScales, collision};
use crate::dns::dem::params::{DemError, DemParams};

/// No cohesion (no parameters).
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct NoCohesion;

impl CohesionLaw for NoCohesion {
    const BATCHED: bool = true;

    fn validate(_p: &DemParams) -> Result<(), DemError> {
        Ok(())
    }

    fn resolve(_p: &DemParams, _set: &SetScales) -> Result<Self, DemError> {
        Ok(NoCohesion)
    }

    #[inline(always)]
    fn range_gap(&self, _d_eq: f64) -> f64 {
        0.0
    }

    #[inline(always)]
    fn force(&self, _d_eq: f64, _s: f64) -> f64 {
        0.0
    }

    fn work(&self, _d_eq: f64, _s: f64) -> f64 {
        0.0
    }

    /// The collision force alone (negated exactly, not subtracted from a zero attraction).
    #[inline(always)]
    fn normal(&self, s: f64, vn: f64, c: &NormalContact, _bonded: &mut bool) -> Option<Normal> {
        let f = collision(c.stiffness, c.zeta, s, vn);
        Some(Normal {
            force: -f,
            load: f,
            in_contact: s < 0.0,
        })
    }
}
