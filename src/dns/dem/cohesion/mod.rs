//! Cohesion between spheres (paper sections 2.3.2 and appendix A): one trait, [`CohesionLaw`],
//! and one file per law, each of which validates its own parameters and solves its constants:
//!
//! * [`none`]: no cohesion, contacts and friction only;
//! * [`hamaker`]: the unmodified Hamaker force (2.13), saturated below s_min, cut off at s_max;
//! * [`gu`]: the Gu, Ozel & Sundaresan (2016) modification (2.14)-(2.16) (the paper's model);
//! * [`jkr`]: JKR adhesive elastic contact after Chen, Li & Marshall (2019).
//!
//! The choice is one serde enum, [`Cohesion`], spelled the same in the DNS case file
//! (`[particle] cohesion = "gu" | "hamaker" | "jkr" | "none"`) and in [`DemParams::cohesion`];
//! its parameters are plain fields of [`DemParams`] (`hamaker`, `surface_energy`,
//! `youngs_modulus`, `poisson_ratio`, `s_min`, `s_max_over_dp`). [`CohesionModel`] holds the
//! solved law of a run. Both enums are generated from the one list at the end of this file, so
//! a new law is a new file with a type implementing [`CohesionLaw`] and one line in that list.
//!
//! Forces are attraction magnitudes (N) as functions of the surface gap s (m); the pair force
//! on particle i is `+F n_ij` (towards j). For unequal spheres the solver passes the equal-size
//! diameter with the same reduced radius, d = 4 r_i r_j / (r_i + r_j): exact for the paper's
//! equal particles, and the right near-contact limit F = A R_eff / (6 s^2) for unequal ones.

use super::params::{DemError, DemParams};
use serde::{Deserialize, Serialize};

/// The particle set a law is solved for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SetScales {
    /// The smallest diameter, m (the diameter of every particle of an equal-sphere set).
    pub d_min: f64,
    /// The largest diameter, m.
    pub d_max: f64,
    /// Whether all diameters are equal (to 1e-12 relative).
    pub monodisperse: bool,
    /// The simulated spring stiffness k, N/m.
    pub stiffness: f64,
}

impl SetScales {
    /// Refuses a polydisperse set for a law solved for one particle size (`what` names it).
    pub fn require_equal_spheres(&self, what: &str) -> Result<(), DemError> {
        if self.monodisperse {
            Ok(())
        } else {
            Err(DemError::InvalidParticles(format!(
                "the {what} cohesion model is solved for one particle size; this set has diameters from {:e} to {:e} m",
                self.d_min, self.d_max
            )))
        }
    }
}

/// The per-pair quantities the normal force of a law may read.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NormalContact {
    /// The spring stiffness k of (2.8), N/m.
    pub stiffness: f64,
    /// The damping coefficient zeta of (2.9) for k, kg/s.
    pub zeta: f64,
    /// zeta / sqrt(k m_pair) of (2.9).
    pub damping_factor: f64,
    /// m_i m_j / (m_i + m_j), kg.
    pub reduced_mass: f64,
    /// The equal-size diameter d_eq, m.
    pub d_eq: f64,
}

/// The normal interaction of a pair: the force along +n on i (attraction positive), the load
/// that sets the Coulomb limit of friction (2.11), and whether the contact carries friction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Normal {
    /// Normal force along +n_ij on particle i, N (attraction positive).
    pub force: f64,
    /// The load of the friction limit mu_f |load|, N.
    pub load: f64,
    /// Whether friction acts.
    pub in_contact: bool,
}

/// The collision force magnitude k delta + zeta v_n of (2.8) (positive = repulsive), 0
/// outside contact.
#[inline(always)]
pub fn collision(stiffness: f64, zeta: f64, s: f64, vn: f64) -> f64 {
    if s >= 0.0 {
        return 0.0;
    }
    -stiffness * s + zeta * vn
}

/// A cohesion law, solved for one run: the force and the work at a surface gap, and what the
/// pair kernels need.
pub trait CohesionLaw: Copy + std::fmt::Debug + PartialEq {
    /// Whether the branch-free block kernel of [`super::batch`] may evaluate the law: its force
    /// depends on the gap only (no contact history) and [`CohesionLaw::force`] is written with
    /// selects, no branches.
    const BATCHED: bool;
    /// Whether the law keeps a contact history per pair (a bond that forms and breaks).
    const HISTORY: bool = false;

    /// Checks the law's parameters in `p`; the error names the field, its value and the range.
    fn validate(p: &DemParams) -> Result<(), DemError>;

    /// The law for a particle set, its constants solved (`p` validated first by the caller).
    fn resolve(p: &DemParams, set: &SetScales) -> Result<Self, DemError>;

    /// The surface gap, as a fraction of d_p, below which two particles count as bonded in
    /// the morphology ([`super::morphology::bond_gap_over_dp`]): contact (0) unless the law
    /// acts at a distance.
    fn bond_gap_over_dp(_p: &DemParams) -> f64 {
        0.0
    }

    /// The largest surface gap at which a pair of equal-size diameter `d_eq` interacts, m.
    fn range_gap(&self, d_eq: f64) -> f64;

    /// The cohesive attraction (N, towards the other sphere) at gap `s` (m) for equal-size
    /// diameter `d_eq`, for a bonded pair where the law has a history.
    fn force(&self, d_eq: f64, s: f64) -> f64;

    /// The work (J) to separate the pair from gap `s` to beyond its range: F = -dW/ds.
    fn work(&self, d_eq: f64, s: f64) -> f64;

    /// The normal interaction at gap `s` with normal approach speed `vn` ((v_i - v_j).n), or
    /// None when the pair does not interact. `bonded` is the pair's contact history (laws with
    /// [`CohesionLaw::HISTORY`] only). The default is DMT additivity, as in the paper: the
    /// spring-dashpot (2.8)-(2.9) plus [`CohesionLaw::force`].
    #[inline(always)]
    fn normal(&self, s: f64, vn: f64, c: &NormalContact, bonded: &mut bool) -> Option<Normal> {
        let _ = bonded;
        let f = collision(c.stiffness, c.zeta, s, vn);
        Some(Normal {
            force: self.force(c.d_eq, s) - f,
            load: f,
            in_contact: s < 0.0,
        })
    }

    /// The contact stiffness that sets the collision time (section 2.5), given the spring's k.
    fn collision_stiffness(&self, k: f64) -> f64 {
        k
    }
}

/// A computation run with the concrete law of a [`CohesionModel`], monomorphised per law (the
/// block kernel's lane loop is one).
pub trait LawVisitor {
    /// The result.
    type Output;
    /// Runs with `law`.
    fn visit<L: CohesionLaw>(self, law: &L) -> Self::Output;
}

/// Generates [`Cohesion`] and [`CohesionModel`] from the list of laws.
macro_rules! cohesion_laws {
    ($( $(#[$doc:meta])* $variant:ident => $module:ident :: $model:ident, )*) => {
        $( pub mod $module; )*

        /// The cohesion law of a run (section 2.3.2 and appendix A). In a case file:
        /// `cohesion = "gu"` (the default), `"hamaker"`, `"jkr"` or `"none"`.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum Cohesion {
            $( $(#[$doc])* $variant, )*
        }

        /// The solved cohesion law of a run: the constants of the chosen [`Cohesion`].
        #[derive(Clone, Copy, Debug, PartialEq)]
        pub enum CohesionModel {
            $( $(#[$doc])* $variant($module::$model), )*
        }

        impl Cohesion {
            /// Every law, in the order of the list.
            pub const ALL: &'static [Cohesion] = &[$(Cohesion::$variant,)*];

            /// Checks the chosen law's parameters in `p`.
            pub fn validate(self, p: &DemParams) -> Result<(), DemError> {
                match self {
                    $( Cohesion::$variant => <$module::$model as CohesionLaw>::validate(p), )*
                }
            }

            /// The law's bond gap over d_p ([`CohesionLaw::bond_gap_over_dp`]).
            pub fn bond_gap_over_dp(self, p: &DemParams) -> f64 {
                match self {
                    $( Cohesion::$variant => <$module::$model as CohesionLaw>::bond_gap_over_dp(p), )*
                }
            }

            /// The name used in case files.
            pub fn name(self) -> &'static str {
                match self {
                    $( Cohesion::$variant => stringify!($module), )*
                }
            }
        }

        impl CohesionModel {
            /// Validates `p` and solves the law it chooses for a particle set.
            pub fn resolve(p: &DemParams, set: &SetScales) -> Result<Self, DemError> {
                p.cohesion.validate(p)?;
                Ok(match p.cohesion {
                    $( Cohesion::$variant => CohesionModel::$variant(
                        <$module::$model as CohesionLaw>::resolve(p, set)?), )*
                })
            }

            /// The choice this law was solved from.
            pub fn choice(&self) -> Cohesion {
                match self {
                    $( CohesionModel::$variant(_) => Cohesion::$variant, )*
                }
            }

            /// Runs `v` with the concrete law.
            #[inline(always)]
            pub fn visit<V: LawVisitor>(&self, v: V) -> V::Output {
                match self {
                    $( CohesionModel::$variant(l) => v.visit(l), )*
                }
            }

            /// [`CohesionLaw::BATCHED`] of the law.
            pub fn batched(&self) -> bool {
                match self {
                    $( CohesionModel::$variant(_) => <$module::$model as CohesionLaw>::BATCHED, )*
                }
            }

            /// [`CohesionLaw::HISTORY`] of the law.
            #[inline(always)]
            pub fn has_history(&self) -> bool {
                match self {
                    $( CohesionModel::$variant(_) => <$module::$model as CohesionLaw>::HISTORY, )*
                }
            }

            /// [`CohesionLaw::range_gap`].
            #[inline(always)]
            pub fn range_gap(&self, d_eq: f64) -> f64 {
                match self {
                    $( CohesionModel::$variant(l) => l.range_gap(d_eq), )*
                }
            }

            /// [`CohesionLaw::force`].
            pub fn force(&self, d_eq: f64, s: f64) -> f64 {
                match self {
                    $( CohesionModel::$variant(l) => l.force(d_eq, s), )*
                }
            }

            /// [`CohesionLaw::work`].
            pub fn work(&self, d_eq: f64, s: f64) -> f64 {
                match self {
                    $( CohesionModel::$variant(l) => l.work(d_eq, s), )*
                }
            }

            /// [`CohesionLaw::normal`].
            #[inline(always)]
            pub fn normal(&self, s: f64, vn: f64, c: &NormalContact, bonded: &mut bool) -> Option<Normal> {
                match self {
                    $( CohesionModel::$variant(l) => l.normal(s, vn, c, bonded), )*
                }
            }

            /// [`CohesionLaw::collision_stiffness`].
            pub fn collision_stiffness(&self, k: f64) -> f64 {
                match self {
                    $( CohesionModel::$variant(l) => l.collision_stiffness(k), )*
                }
            }
        }
    };
}

// The laws: `Variant => file::Model`. A new law is one file and one line here.
cohesion_laws! {
    /// No cohesion: contacts and friction only.
    None => none::NoCohesion,
    /// The unmodified Hamaker force (2.13), saturated below s_min and cut off at s_max.
    Hamaker => hamaker::HamakerModel,
    /// The Gu, Ozel & Sundaresan (2016) modification (2.14)-(2.16), the paper's model: the work
    /// of separation does not depend on the artificial spring stiffness k. The default.
    Gu => gu::GuModel,
    /// JKR adhesive elastic contact after Chen, Li & Marshall (2019): real stiffness, a contact
    /// history, independent of k.
    Jkr => jkr::JkrModel,
}

impl Default for Cohesion {
    /// Gu, Ozel & Sundaresan (2016), the paper's model.
    fn default() -> Self {
        Cohesion::Gu
    }
}

pub use gu::GuModel;
pub use hamaker::{HamakerModel, hamaker_force, hamaker_potential, hamaker_work};
pub use jkr::JkrModel;
pub use none::NoCohesion;

/// Checks `lo_excl < v <= hi_incl` (finite), else the error naming `name` and `allowed`.
pub(crate) fn check_range(
    name: &'static str,
    v: f64,
    lo_excl: f64,
    hi_incl: f64,
    allowed: &'static str,
) -> Result<(), DemError> {
    if v.is_finite() && v > lo_excl && v <= hi_incl {
        Ok(())
    } else {
        Err(DemError::InvalidParameter {
            name,
            value: v,
            allowed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central difference of the work: F = -dW/ds for every law, away from the law's kinks.
    fn check_force_is_minus_work_derivative(p: &DemParams, gaps: &[f64]) {
        let d = 20e-6;
        let set = SetScales {
            d_min: d,
            d_max: d,
            monodisperse: true,
            stiffness: p.spring_stiffness(1.0),
        };
        let law = CohesionModel::resolve(p, &set).unwrap();
        for &s in gaps {
            let h = 1e-6 * s.abs().max(1e-11);
            let dw = (law.work(d, s + h) - law.work(d, s - h)) / (2.0 * h);
            let f = law.force(d, s);
            let scale = f.abs().max(1e-3 * law.force(d, gaps[0]).abs());
            assert!(
                (-dw - f).abs() <= 1e-5 * scale,
                "{:?} s = {s:e}: -dW/ds = {:e}, F = {f:e}",
                p.cohesion,
                -dw
            );
        }
    }

    #[test]
    fn every_law_force_is_minus_the_derivative_of_its_work() {
        let d = 20e-6_f64;
        let base = DemParams {
            hamaker: 1e-20,
            ..DemParams::default()
        };
        // Hamaker: saturated below s_min = 1 nm, (2.13) up to s_max = d/4, zero beyond.
        let p = DemParams {
            cohesion: Cohesion::Hamaker,
            ..base.clone()
        };
        check_force_is_minus_work_derivative(&p, &[-2e-9, 0.5e-9, 3e-9, 1e-7, 2e-6, 0.3 * d]);
        // Gu et al.: saturated below s_min^s, shifted Hamaker up to s_max, zero beyond.
        let p = DemParams {
            cohesion: Cohesion::Gu,
            ..base.clone()
        };
        let gu = match CohesionModel::resolve(
            &p,
            &SetScales {
                d_min: d,
                d_max: d,
                monodisperse: true,
                stiffness: 10.0,
            },
        )
        .unwrap()
        {
            CohesionModel::Gu(g) => g,
            other => panic!("{other:?}"),
        };
        let sm = gu.s_min_shifted;
        check_force_is_minus_work_derivative(&p, &[-2e-9, 0.5 * sm, 1.5 * sm, 1e-7, 2e-6, 0.3 * d]);
        // JKR: the bonded branch from compression through equilibrium to necking.
        let p = DemParams {
            cohesion: Cohesion::Jkr,
            ..base.clone()
        };
        let j = JkrModel::new(
            crate::model::groups::surface_energy(
                1e-20,
                crate::model::groups::SURFACE_ENERGY_DISTANCE,
            ),
            p.youngs_modulus,
            p.poisson_ratio,
            d,
        );
        let dc = j.critical_overlap;
        check_force_is_minus_work_derivative(&p, &[-3.0 * dc, -dc, -0.2 * dc, 0.3 * dc, 0.9 * dc]);
        // None: nothing.
        let p = DemParams {
            cohesion: Cohesion::None,
            ..base
        };
        let set = SetScales {
            d_min: d,
            d_max: d,
            monodisperse: true,
            stiffness: 10.0,
        };
        let law = CohesionModel::resolve(&p, &set).unwrap();
        assert_eq!((law.force(d, -1e-9), law.work(d, -1e-9)), (0.0, 0.0));
    }

    #[test]
    fn the_choice_round_trips_and_each_law_names_its_bad_parameter() {
        for &c in Cohesion::ALL {
            let text = serde_json::to_string(&c).unwrap();
            assert_eq!(text, format!("\"{}\"", c.name()));
            assert_eq!(serde_json::from_str::<Cohesion>(&text).unwrap(), c);
        }
        let e = serde_json::from_str::<Cohesion>("\"dmt\"")
            .unwrap_err()
            .to_string();
        assert!(e.contains("gu") && e.contains("jkr"), "{e}");
        for (cohesion, p, key) in [
            (
                Cohesion::Gu,
                DemParams {
                    hamaker: -1.0,
                    ..DemParams::default()
                },
                "hamaker",
            ),
            (
                Cohesion::Hamaker,
                DemParams {
                    hamaker: 1.0,
                    ..DemParams::default()
                },
                "hamaker",
            ),
            (
                Cohesion::Jkr,
                DemParams {
                    poisson_ratio: 0.5,
                    ..DemParams::default()
                },
                "poisson_ratio",
            ),
            (
                Cohesion::Jkr,
                DemParams {
                    youngs_modulus: 0.0,
                    ..DemParams::default()
                },
                "youngs_modulus",
            ),
            (
                Cohesion::Jkr,
                DemParams {
                    surface_energy: Some(-1.0),
                    ..DemParams::default()
                },
                "surface_energy",
            ),
        ] {
            let msg = cohesion.validate(&p).unwrap_err().to_string();
            assert!(
                msg.contains(&format!("`{key}`")) && msg.contains("allowed"),
                "{msg}"
            );
        }
        // A law without a parameter accepts any value of the others'.
        Cohesion::None
            .validate(&DemParams {
                hamaker: -1.0,
                ..DemParams::default()
            })
            .unwrap();
    }
}
