//! The case file of a coupled run (TOML): every physical and numerical parameter, the paper's
//! section 2 values as defaults, one parser and one validation pass before any work.
//!
//! ```toml
//! preset = "re30"              # re30 | re43 | re64: grid 32/64/128 and target Re_lambda 30/43/64
//! [particle]
//! cohesion = "gu"              # gu | hamaker | jkr | none
//! adhesion_number = 3.0        # Ad = 2 gamma / (rho_p u_rms^2 d_p), or give `hamaker` (J)
//! [aggregate]
//! diameter_over_dp = 10        # D / d_p; N_p = 682 (10), 5484 (20) or 0.684 (D/d_p)^3
//! ```
//!
//! Every key of every table is listed in the field docs below; unknown keys are errors.
//! When `adhesion_number` is given, A follows from it with the domain u_rms measured at release
//! (A = 12 pi delta^2 Ad rho_p u_rms^2 d_p, delta = 0.165 nm), since u_rms of the forced flow is an
//! outcome of the forcing, not an input.
//!
//! The particle table is `[particle]`, as in the model's case file; the earlier spelling
//! `[particles]` is still read, with a deprecation message on stderr.

use super::outcome::OutcomeRules;
use crate::dns::coupling::drag::DragLaw;
use crate::dns::coupling::filter::FilterKernel;
use crate::dns::coupling::{BalanceLambda, FluidSampling, MeanMode, OneWayDragAlpha};
use crate::dns::dem::cohesion::jkr::{DEFAULT_POISSON_RATIO, DEFAULT_YOUNGS_MODULUS};
use crate::dns::dem::{Cohesion, DemError, DemParams};
use crate::dns::fluid::{CflMeasure, InterphaseScheme};
use crate::model::groups::SURFACE_ENERGY_DISTANCE;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Error in a case file: names the key, its value and the allowed range.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file could not be read.
    #[error("case file {path}: {msg}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        msg: String,
    },
    /// TOML syntax error or unknown key (the message carries line and column).
    #[error("case file {path}: {msg}")]
    Parse {
        /// The file.
        path: String,
        /// The parser's message.
        msg: String,
    },
    /// A value outside its allowed range.
    #[error("`{key}` = {value} is invalid: allowed {allowed}")]
    Invalid {
        /// Dotted key.
        key: &'static str,
        /// The value given.
        value: String,
        /// The allowed range.
        allowed: std::borrow::Cow<'static, str>,
    },
    /// An invalid value of a file, with the file and the value's line and column (none when
    /// the key is not written in the file, as for a default that conflicts with a given value).
    #[error("case file {path}{}: {inner}", at.map_or(String::new(), |(l, c)| format!(", line {l}, column {c}")))]
    At {
        /// The file.
        path: String,
        /// 1-based line and column of the value.
        at: Option<(usize, usize)>,
        /// The error (not a `source`: the message holds it, once).
        inner: Box<CaseError>,
    },
}

impl From<CaseError> for crate::dns::coupling::CouplingError {
    fn from(e: CaseError) -> Self {
        crate::dns::coupling::CouplingError::Case(Box::new(e))
    }
}

/// The paper's three flow presets (table 1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Preset {
    /// 32^3, Re_lambda = 30.
    Re30,
    /// 64^3, Re_lambda = 43.
    Re43,
    /// 128^3, Re_lambda = 64.
    Re64,
}

impl Preset {
    /// (grid N, target Re_lambda).
    pub fn values(self) -> (usize, f64) {
        match self {
            Preset::Re30 => (32, 30.0),
            Preset::Re43 => (64, 43.0),
            Preset::Re64 => (128, 64.0),
        }
    }
}

/// `[flow]`: the flow solver's grid, box and time step (the numerics of the gas phase; the gas
/// itself is `[fluid]`, its turbulence `[turbulence]`, as in the model's case file).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FlowSection {
    /// Cells per side N (default: from the preset, else 32).
    pub grid: Option<usize>,
    /// Box side L / d_p (paper: 400).
    pub box_over_dp: f64,
    /// Convective CFL number (0.5).
    pub cfl: f64,
    /// How the CFL number measures the flow speed: "pointwise" (default; the largest cell
    /// speed) or "component_maxima" (max|u| + max|v| + max|w|, the earlier default). See
    /// [`crate::dns::fluid::CflMeasure`].
    pub cfl_measure: CflMeasure,
}

impl Default for FlowSection {
    fn default() -> Self {
        FlowSection {
            grid: None,
            box_over_dp: 400.0,
            cfl: 0.5,
            cfl_measure: CflMeasure::Pointwise,
        }
    }
}

/// `[fluid]`: the gas, with the key names of the model's case file (air by default).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FluidSection {
    /// Density rho, kg/m^3 (1.2).
    pub density: f64,
    /// Kinematic viscosity nu, m^2/s (1.5e-5).
    pub kinematic_viscosity: f64,
}

impl Default for FluidSection {
    fn default() -> Self {
        FluidSection {
            density: 1.2,
            kinematic_viscosity: 1.5e-5,
        }
    }
}

/// `[turbulence]`: the turbulence the aggregate meets, what the linear forcing (2.3) holds and
/// where the field starts. The model's case file names the local turbulence in the same table
/// (`epsilon` is the same dissipation rate in both).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TurbulenceSection {
    /// Target Taylor-microscale Reynolds number (default: from the preset, else 30).
    pub re_lambda: Option<f64>,
    /// What the linear forcing (2.3) holds, during the hold and after release: "re_lambda"
    /// (default: `re_lambda` or the preset's), "epsilon" (the dissipation `epsilon`, e.g.
    /// table 1's 8640 m^2/s^3 at Re_lambda = 64, whose d_p/eta = 0.80 the Re_lambda controller
    /// does not reach in this box) or "none" (Q_t = 0: decaying turbulence, or a fluid at rest
    /// that only the particles move).
    pub forcing: FlowForcing,
    /// The dissipation rate held by `forcing = "epsilon"`, m^2/s^3.
    pub epsilon: Option<f64>,
    /// Seed of the initial random field (1).
    pub seed: u64,
    /// A saved turbulence field (`gtab turbulence --out`) to start from instead of spinning up.
    pub field: Option<PathBuf>,
}

impl Default for TurbulenceSection {
    fn default() -> Self {
        TurbulenceSection {
            re_lambda: None,
            forcing: FlowForcing::ReLambda,
            epsilon: None,
            seed: 1,
            field: None,
        }
    }
}

/// What the forcing of the coupled run holds (`turbulence.forcing`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum FlowForcing {
    /// The Taylor-microscale Reynolds number (the controller of [`crate::dns::fluid::forcing`]).
    #[default]
    ReLambda,
    /// The dissipation rate `turbulence.epsilon`.
    Epsilon,
    /// No forcing (Q_t = 0; the mean interphase force is still removed).
    None,
}

/// `[particle]`: the solid phase.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ParticleSection {
    /// Particle diameter d_p, m (20e-6).
    pub diameter: f64,
    /// Particle density rho_p, kg/m^3 (2650).
    pub density: f64,
    /// Restitution coefficient e (0.9).
    pub restitution: f64,
    /// Friction coefficient mu_f (0.1).
    pub friction: f64,
    /// Real stiffness k_r, N/m (7000).
    pub real_stiffness: f64,
    /// k_r / k (700).
    pub stiffness_ratio: f64,
    /// Particle steps per collision time tau_col (20).
    pub collision_steps: f64,
    /// Neighbour-list skin as a fraction of d_p (0.3): pairs are listed up to the interaction
    /// range plus the skin, and the list is rebuilt once a particle has moved half of it. A
    /// numerical choice only: the forces, and so the run's bits, do not depend on it (pairs
    /// beyond the range add exact zeros); larger skins rebuild less often and list more pairs.
    /// 0.3 (the DEM's own default is 0.1, for a packed aggregate alone): shed particles carried
    /// by the flow rebuild the list every few sub-steps, 144 builds in 2 tau_f after breakup at
    /// 128^3 with 0.1 against 53 with 0.3 and the same cost while packed (BENCHMARKS).
    pub skin_over_dp: f64,
    /// Cohesion law: "gu" (default, Gu, Ozel & Sundaresan 2016, the paper's), "hamaker"
    /// (unmodified (2.13)), "jkr" (Chen, Li & Marshall 2019) or "none"
    /// ([`crate::dns::dem::cohesion`]).
    pub cohesion: Cohesion,
    /// Hamaker constant A, J (give this or `adhesion_number`; for "jkr", or `surface_energy`).
    pub hamaker: Option<f64>,
    /// Adhesion number Ad = 2 gamma / (rho_p u_rms^2 d_p) (give this or `hamaker`).
    pub adhesion_number: Option<f64>,
    /// JKR surface energy gamma, J/m^2. Default: A / (24 pi delta^2) of the case's A (given, or
    /// from `adhesion_number` at release), delta = 0.165 nm (section 2.1).
    pub surface_energy: Option<f64>,
    /// JKR: Young's modulus E_s of the particle material, Pa (7e10, a silica glass).
    pub youngs_modulus: f64,
    /// JKR: Poisson ratio of the particle material (0.25, a silica glass).
    pub poisson_ratio: f64,
}

impl Default for ParticleSection {
    fn default() -> Self {
        ParticleSection {
            diameter: 20e-6,
            density: 2650.0,
            restitution: 0.9,
            friction: 0.1,
            real_stiffness: 7000.0,
            stiffness_ratio: 700.0,
            collision_steps: 20.0,
            skin_over_dp: 0.3,
            cohesion: Cohesion::Gu,
            hamaker: None,
            adhesion_number: None,
            surface_energy: None,
            youngs_modulus: DEFAULT_YOUNGS_MODULUS,
            poisson_ratio: DEFAULT_POISSON_RATIO,
        }
    }
}

impl ParticleSection {
    /// The Hamaker constant at release, with the domain u_rms measured then (m/s): `hamaker`,
    /// else from `adhesion_number`, else (JKR) the A of `surface_energy`; 0 without cohesion.
    pub fn release_hamaker(&self, u_rms: f64) -> f64 {
        match (self.cohesion, self.hamaker, self.adhesion_number) {
            (Cohesion::None, _, _) => 0.0,
            (_, Some(a), _) => a,
            (_, None, Some(ad)) => crate::model::groups::hamaker_from_adhesion(
                ad,
                self.density,
                u_rms,
                self.diameter,
                SURFACE_ENERGY_DISTANCE,
            ),
            (_, None, None) => self.surface_energy.map_or(0.0, |g| {
                crate::model::groups::hamaker_from_surface_energy(g, SURFACE_ENERGY_DISTANCE)
            }),
        }
    }

    /// The DEM parameters of the particle table with Hamaker constant `hamaker` (J): the chosen
    /// law, or none when A is 0 and the law needs it.
    pub fn dem_params(&self, hamaker: f64) -> Result<DemParams, DemError> {
        let explicit_gamma = self.cohesion == Cohesion::Jkr && self.surface_energy.is_some();
        let params = DemParams {
            restitution: self.restitution,
            friction: self.friction,
            real_stiffness: self.real_stiffness,
            stiffness_ratio: self.stiffness_ratio,
            collision_steps: self.collision_steps,
            skin_over_dp: self.skin_over_dp,
            cohesion: if hamaker > 0.0 || explicit_gamma {
                self.cohesion
            } else {
                Cohesion::None
            },
            hamaker,
            surface_energy: self.surface_energy,
            youngs_modulus: self.youngs_modulus,
            poisson_ratio: self.poisson_ratio,
            ..DemParams::default()
        };
        params.validate()?;
        Ok(params)
    }
}

/// `[aggregate]`: the initial clump.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AggregateSection {
    /// D / d_p (10).
    pub diameter_over_dp: f64,
    /// Number of particles (default 682 for D = 10 d_p, 5484 for 20 d_p, else 0.684 (D/d_p)^3).
    pub n_p: Option<usize>,
    /// An aggregate file (JSON from `gtab pack`, or text `x y z` per line in metres) to load
    /// instead of packing; it is re-centred in the box.
    pub file: Option<PathBuf>,
    /// An aggregate built into the program instead of a file: "d10_n682" or "d20_n5484" (the
    /// paper's two packed aggregates, calibration/aggregates/*.json, for d_p = 20 um), or "auto":
    /// the built-in one whose D/d_p and N_p match the case, else packing (so that a campaign can
    /// vary D/d_p).
    pub builtin: Option<String>,
    /// Packing seed (1).
    pub seed: u64,
    /// A loaded aggregate must be one cluster, every particle joined to the others by centre
    /// distances of at most `diagnostics.link_over_dp` d_p (true); false runs a file of
    /// several clusters.
    pub require_connected: bool,
}

impl Default for AggregateSection {
    fn default() -> Self {
        AggregateSection {
            diameter_over_dp: 10.0,
            n_p: None,
            file: None,
            builtin: None,
            seed: 1,
            require_connected: true,
        }
    }
}

impl AggregateSection {
    /// The JSON text of the built-in aggregate the section names (resolving "auto" by D/d_p and
    /// N_p), or None to load a file or pack.
    pub fn builtin_text(&self) -> Option<&'static str> {
        let name = match self.builtin.as_deref()? {
            "auto" => format!(
                "d{}_n{}",
                self.diameter_over_dp.round() as i64,
                self.particles()
            ),
            b => b.to_string(),
        };
        BUILTIN_AGGREGATES
            .iter()
            .find(|(n, _)| *n == name)
            .map(|(_, text)| *text)
    }

    /// The number of particles N_p.
    pub fn particles(&self) -> usize {
        self.n_p.unwrap_or({
            let r = self.diameter_over_dp;
            if (r - 10.0).abs() < 1e-9 {
                682
            } else if (r - 20.0).abs() < 1e-9 {
                5484
            } else {
                (0.684 * r * r * r).round().max(1.0) as usize
            }
        })
    }
}

/// `[coupling]`: the two-way coupling of section 2.4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CouplingSection {
    /// Two-way coupling (true) or one-way coupling (false: alpha = 1, F_inter = 0 in the fluid).
    pub two_way: bool,
    /// Filter width delta_f / d_p, as a FWHM (8).
    pub filter_width_over_dp: f64,
    /// Shape of the filter kernel: "implicit_diffusion" (default: one backward-Euler step of the
    /// diffusion by approximate factorisation, the implicit solve the paper describes, as NGA2
    /// writes it; exponential tails) or "gaussian" (the exact lattice Gaussian, the default
    /// until 2026-12-24), both of variance sigma^2 = (delta_f/2.3548)^2
    /// ([`crate::dns::coupling::filter::FilterKernel`]; VALIDATION, "Ad = 3: which load makes
    /// the packing yield": at Ad = 3 the implicit step's load yields the packing about twice as
    /// late).
    pub filter_kernel: FilterKernel,
    /// How F_inter enters the fluid's step: "step_impulse" (default: the particles' impulse
    /// of the step, once, so the two phases exchange exactly the same momentum in each step) or
    /// "ab2" (extrapolated with convection, which leaves an undamped period-2 slip in dense
    /// regions; [`crate::dns::fluid::InterphaseScheme`]).
    pub interphase_scheme: InterphaseScheme,
    /// Drag law F(alpha, Re_p): "tenneti" (default, Tenneti et al. 2011 as published),
    /// "tenneti_nga2" (the same fit as NGA2 writes it), "schiller_naumann" or "stokes".
    pub drag: DragLaw,
    /// With one-way coupling, the alpha the drag law reads: "unity" (default: alpha = 1, the
    /// fluid's own value, so Tenneti's F is its dilute limit) or "filtered" (the particles'
    /// filtered alpha (2.17), kept from the fluid, as NGA2's drag reads it;
    /// [`crate::dns::coupling::force::OneWayDragAlpha`]). Two-way runs ignore it.
    pub one_way_drag_alpha: OneWayDragAlpha,
    /// Include the resolved-stress force rho V_p div(tau) of (2.19) (true).
    pub resolved_stress: bool,
    /// Apply the fluid torque (A1) to the particles (false, as in the paper's runs; appendix A
    /// varies it).
    pub fluid_torque: bool,
    /// Fluid step bound dt <= `particle_cfl` dx / max|v_p| (section 2.5: 1).
    pub particle_cfl: f64,
    /// Particle sub-step bound of the two-way drag: z = dt_p max_i gamma_i (1 + Lambda_i) / m_i
    /// <= this (1), with gamma (1 + Lambda) / m the coupled relaxation rate of a dense region's
    /// mean motion ([`crate::dns::coupling::force`]). Heun's method multiplies such a mode by 1 - z + z^2/2
    /// per sub-step: stable for z < 2, and falling with z up to z = 1, so up to 1 a faster mode
    /// never decays more slowly than a slower one. (The earlier default was 0.5; on the 128^3 case
    /// 0.25, 0.5, 1 and 1.5 give the same N_c, R_g and surface stress over 3 tau_f to 0.2 %,
    /// VALIDATION, coupled runs.) In a packed aggregate on the 128^3 grid this, not tau_col / 20,
    /// sets the sub-step.
    pub coupled_rate_step: f64,
    /// How the two-way drag's mean mode (the dense region's motion relative to the mixture,
    /// at the coupled rate) is integrated: "explicit" (default: in the Heun stages, bounded by
    /// `coupled_rate_step`) or "exponential" (its exact exponential after each sub-step, the
    /// stages keeping the motion relative to the local mean; the collisions then set the
    /// sub-step, [`crate::dns::coupling::force`]).
    pub mean_mode: MeanMode,
    /// DEM sub-steps per evaluation of the fluid force (1): a multi-rate step for stiff
    /// contacts. The fluid force is evaluated at the first RK stage of every
    /// `fluid_force_every`-th sub-step and held over the group, the contacts at every stage as
    /// always (the exponential mean mode still relaxes after every sub-step). About sqrt(k / 10 N/m) keeps
    /// the fluid force's own step where the k = 10 N/m runs have it
    /// ([`crate::dns::dem::DemSolver::set_external_force_every`]).
    pub fluid_force_every: u32,
    /// Where along its path in a fluid step a particle's force reads the frozen fluid (its
    /// velocity, Lambda, div(tau), alpha and the drag coefficient): "every_stage" (default, at
    /// the particle's position at every RK stage of every sub-step) or "step_start" (once, at
    /// the step's start, held over the sub-steps; the force's dependence on the particle's own
    /// velocity stays live; [`crate::dns::coupling::FluidSampling`]).
    pub fluid_sampling: FluidSampling,
    /// The mass ratio Lambda the two-way drag's within-step balance gives each face point:
    /// "filtered" (default: rho_p (1 - alpha) / (rho alpha) of the filtered alpha) or
    /// "stencil_mass" (the particle mass of the point's trilinear stencil over the fluid mass of
    /// a cell; [`crate::dns::coupling::BalanceLambda`]). The paper has no such balance; where a
    /// dense region's mean mode relaxes within a step this ratio sets the impulse a step can
    /// give the particles.
    pub balance_lambda: BalanceLambda,
}

impl Default for CouplingSection {
    fn default() -> Self {
        CouplingSection {
            two_way: true,
            filter_width_over_dp: 8.0,
            filter_kernel: FilterKernel::ImplicitDiffusion,
            interphase_scheme: InterphaseScheme::StepImpulse,
            drag: DragLaw::Tenneti,
            one_way_drag_alpha: OneWayDragAlpha::Unity,
            resolved_stress: true,
            fluid_torque: false,
            particle_cfl: 1.0,
            coupled_rate_step: 1.0,
            mean_mode: MeanMode::Explicit,
            fluid_force_every: 1,
            fluid_sampling: FluidSampling::EveryStage,
            balance_lambda: BalanceLambda::Filtered,
        }
    }
}

/// When to release the held aggregate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReleaseRule {
    /// At the end of the hold.
    #[default]
    AfterHold,
    /// After the hold, at the first step where the surface stress is within
    /// `release_tolerance` of the domain mean rho <|u'|^2> (section 3.2).
    SurfaceStress,
}

/// Which stress the surface-stress release rule compares with the domain stress.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ReleaseStress {
    /// The shell of cells around the aggregate (timeseries `shell_stress`).
    #[default]
    Shell,
    /// The fluid at the particles, section 3.2's formula (timeseries `surface_stress`): inside a
    /// held, packed aggregate two-way coupling brings it to rest, 0.1-0.6 % of the domain stress
    /// on the 128^3 grid, so the rule then waits `release_max_eddy_times`.
    Particles,
}

/// `[protocol]`: hold, release and end of the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProtocolSection {
    /// Hold time in large-eddy times k/epsilon (measured as it goes) from a fresh field (3.0).
    pub hold_eddy_times: f64,
    /// Hold time in large-eddy times when starting from a saved turbulence field (0.5).
    pub hold_eddy_times_from_field: f64,
    /// Release rule (after_hold).
    pub release: ReleaseRule,
    /// The stress the surface-stress rule compares ("shell", default, or "particles").
    pub release_stress: ReleaseStress,
    /// Relative tolerance of the surface-stress release rule (0.1).
    pub release_tolerance: f64,
    /// Longest extra wait for the surface-stress rule, in eddy times; then release anyway (2).
    pub release_max_eddy_times: f64,
    /// During the hold, the held particles exchange momentum with the fluid (true, default: the
    /// fluid inside the held aggregate comes to rest) or only displace it through alpha
    /// (false). The paper does not say. Its release criterion, rho u'^2|_c at the particles
    /// "approximately equal to the global fluid stress at t = 0" (section 3.2), can only be met
    /// when the fluid at the held particles keeps its turbulent fluctuations, which is what
    /// `false` gives (in NGA2 a fixed particle is not advanced and sends no momentum).
    pub hold_exchange: bool,
    /// End time after release in tau_f (paper: 1000).
    pub end_tau_f: f64,
    /// Stop early once N_c falls to this fraction of N_c0 (0.1; 0 = never).
    pub stop_fraction: f64,
    /// A label naming this realisation of the turbulence in result.json (default: the
    /// field's file stem and the hold, see [`super::output::RunResult::realisation`]).
    pub realisation: Option<String>,
}

impl Default for ProtocolSection {
    fn default() -> Self {
        ProtocolSection {
            hold_eddy_times: 3.0,
            hold_eddy_times_from_field: 0.5,
            release: ReleaseRule::AfterHold,
            release_stress: ReleaseStress::Shell,
            release_tolerance: 0.1,
            release_max_eddy_times: 2.0,
            hold_exchange: true,
            end_tau_f: 1000.0,
            stop_fraction: 0.1,
            realisation: None,
        }
    }
}

/// How N_c is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ClumpMeasure {
    /// The paper's alpha < threshold region when the mesh resolves the aggregate (it holds at
    /// least half the particles at release), otherwise the largest particle cluster.
    #[default]
    Auto,
    /// Always the alpha region (section 3.2).
    Alpha,
    /// Always the largest particle cluster.
    Cluster,
}

/// Where alpha is read to place a particle in V_c = {x : alpha(x) < alpha_c} (section 3.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum ClumpAlpha {
    /// alpha interpolated (trilinearly, from the cell centres) to the particle's centre: the
    /// paper's alpha(x) at x = x_p. The default: a rigid aggregate moving and turning across
    /// the 128^3 mesh keeps its N_c to +-0.3 % (VALIDATION, "Ad = 3: what the early drop of
    /// N_c is").
    #[default]
    Interpolated,
    /// The value of the cell holding the particle (the earlier measure): a rigid aggregate
    /// crossing the mesh changes N_c by +-3 % as surface cells of ~35 particles cross
    /// alpha_c, more than the 1 % that dates breakup.
    Cell,
}

/// `[diagnostics]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DiagnosticsSection {
    /// alpha threshold of V_c (0.75).
    pub alpha_threshold: f64,
    /// N_c measure (auto).
    pub clump_measure: ClumpMeasure,
    /// Where the alpha measure reads alpha for a particle (interpolated).
    pub clump_alpha: ClumpAlpha,
    /// Cluster link distance, centre to centre, over d_p: contact or cohesion range (1.25).
    pub link_over_dp: f64,
    /// Width of the shell of the shell stress, over d_p (8, the filter width delta_f); at
    /// least two cells are taken.
    pub shell_width_over_dp: f64,
    /// Depth of the surface layer of the slip diagnostic, over d_p (2: the outer two particle
    /// layers; interior is deeper than twice this).
    pub surface_depth_over_dp: f64,
    /// Outcome thresholds.
    pub outcome: OutcomeRules,
}

impl Default for DiagnosticsSection {
    fn default() -> Self {
        DiagnosticsSection {
            alpha_threshold: 0.75,
            clump_measure: ClumpMeasure::Auto,
            clump_alpha: ClumpAlpha::Interpolated,
            link_over_dp: 1.25,
            shell_width_over_dp: 8.0,
            surface_depth_over_dp: 2.0,
            outcome: OutcomeRules::default(),
        }
    }
}

/// `[output]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputSection {
    /// Write a VTK frame (fluid `.vti`, particles `.vtu`, listed in `run.pvd` with its time) at
    /// release and then every this many tau_f after release; 0 = none. Default (absent):
    /// `protocol.end_tau_f / 4`, five frames over a run that goes to its end, whatever its
    /// length (a frame holds 9 doubles per cell: 2.4 MB at 32^3, 151 MB at 128^3, so a fixed
    /// interval would fill a disk over the paper's 1000 tau_f). See [`OutputSection::vtk_interval`].
    pub vtk_every_tau_f: Option<f64>,
    /// Deprecated (use `vtk_every_tau_f`): also write a VTK frame every this many fluid steps
    /// after release (0 = never, the default).
    pub vtk_every: u64,
    /// Write a checkpoint every this many fluid steps (100).
    pub checkpoint_every: u64,
}

impl OutputSection {
    /// The interval between VTK frames in tau_f for a run to `end_tau_f` (0 = no frames).
    pub fn vtk_interval(&self, end_tau_f: f64) -> f64 {
        self.vtk_every_tau_f.unwrap_or(end_tau_f / 4.0)
    }
}

impl Default for OutputSection {
    fn default() -> Self {
        OutputSection {
            vtk_every_tau_f: None,
            vtk_every: 0,
            checkpoint_every: 100,
        }
    }
}

/// A whole case file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Case {
    /// Flow preset (sets `flow.grid` and `turbulence.re_lambda` where they are not given).
    pub preset: Option<Preset>,
    /// `[flow]`.
    pub flow: FlowSection,
    /// `[fluid]`.
    pub fluid: FluidSection,
    /// `[turbulence]`.
    pub turbulence: TurbulenceSection,
    /// `[particle]` (read from `[particles]` too, with a deprecation message).
    pub particle: ParticleSection,
    /// `[aggregate]`.
    pub aggregate: AggregateSection,
    /// `[coupling]`.
    pub coupling: CouplingSection,
    /// `[protocol]`.
    pub protocol: ProtocolSection,
    /// `[diagnostics]`.
    pub diagnostics: DiagnosticsSection,
    /// `[output]`.
    pub output: OutputSection,
}

/// Aggregates built into the program (name, JSON text in the `gtab pack` format).
pub const BUILTIN_AGGREGATES: &[(&str, &str)] = &[
    (
        "d10_n682",
        include_str!("../../../calibration/aggregates/d10_n682.json"),
    ),
    (
        "d20_n5484",
        include_str!("../../../calibration/aggregates/d20_n5484.json"),
    ),
];

/// The embedded default small case of `gtab simulate` without a case file.
pub const DEFAULT_CASE: &str = include_str!("default_case.toml");

/// The deprecation message of the `[particles]` spelling of `[particle]`.
pub const PARTICLES_DEPRECATED: &str = "the table `[particles]` is deprecated: write `[particle]` (the model's name); `[particles]` is still read in this release";

/// Keys of the earlier `[flow]` table that moved, as (old key, new key): the gas to `[fluid]`
/// and the turbulence to `[turbulence]`, the names of the model's case file. Read in this
/// release with a deprecation message ([`Case::parse`]).
pub const MOVED_KEYS: &[(&str, &str)] = &[
    ("flow.nu", "fluid.kinematic_viscosity"),
    ("flow.rho", "fluid.density"),
    ("flow.re_lambda", "turbulence.re_lambda"),
    ("flow.forcing", "turbulence.forcing"),
    ("flow.epsilon", "turbulence.epsilon"),
    ("flow.seed", "turbulence.seed"),
    ("flow.turbulence", "turbulence.field"),
];

/// The deprecation message of a moved key.
pub fn moved_key_message(old: &str, new: &str) -> String {
    format!("the key `{old}` is deprecated: write `{new}`; `{old}` is still read in this release")
}

/// The earlier spelling of a key of this release (for the line of an error in an old file).
fn legacy_spelling(key: &str) -> Option<String> {
    if let Some(rest) = key.strip_prefix("particle.") {
        return Some(format!("particles.{rest}"));
    }
    MOVED_KEYS
        .iter()
        .find(|(_, new)| *new == key)
        .map(|(old, _)| old.to_string())
}

/// Moves the earlier spellings (`[particles]`, [`MOVED_KEYS`]) of a parsed case to this
/// release's tables and returns one deprecation message each; a value given in both spellings
/// is an error naming both.
fn migrate_legacy(t: &mut toml::Table) -> Result<Vec<String>, String> {
    let mut warnings = Vec::new();
    if let Some(old) = t.remove("particles") {
        if t.contains_key("particle") {
            return Err("both `[particles]` and `[particle]` are given: keep `[particle]`".into());
        }
        t.insert("particle".into(), old);
        warnings.push(PARTICLES_DEPRECATED.to_string());
    }
    for (old, new) in MOVED_KEYS {
        let (ot, ok) = old.split_once('.').expect("dotted");
        let (nt, nk) = new.split_once('.').expect("dotted");
        let Some(v) = t
            .get_mut(ot)
            .and_then(|x| x.as_table_mut())
            .and_then(|x| x.remove(ok))
        else {
            continue;
        };
        let dest = t
            .entry(nt)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        let Some(dest) = dest.as_table_mut() else {
            return Err(format!("`{nt}` must be a table"));
        };
        if dest.contains_key(nk) {
            return Err(format!("both `{old}` and `{new}` are given: keep `{new}`"));
        }
        dest.insert(nk.into(), v);
        warnings.push(moved_key_message(old, new));
    }
    Ok(warnings)
}

impl Case {
    /// Parses TOML text (`origin` names the file in errors) and validates it. Deprecation
    /// messages go to stderr ([`Case::parse`] returns them instead).
    pub fn from_toml(text: &str, origin: &str) -> Result<Case, CaseError> {
        let (case, warnings) = Case::parse(text, origin)?;
        for w in warnings {
            eprintln!("warning: case file {origin}: {w}");
        }
        Ok(case)
    }

    /// [`Case::from_toml`] returning the deprecation messages.
    pub fn parse(text: &str, origin: &str) -> Result<(Case, Vec<String>), CaseError> {
        let parse_err = |msg: String| CaseError::Parse {
            path: origin.to_string(),
            msg: crate::model::error::clip(msg.trim_end(), 2000).into_owned(),
        };
        // The earlier spellings are moved to this release's tables first; a file without them
        // is read straight from its text, so parse errors keep their line and column.
        let mut table: toml::Table = toml::from_str(text).map_err(|e| parse_err(e.to_string()))?;
        let warnings = migrate_legacy(&mut table).map_err(parse_err)?;
        let case: Case = if warnings.is_empty() {
            toml::from_str(text).map_err(|e| parse_err(e.to_string()))?
        } else {
            table
                .try_into()
                .map_err(|e: toml::de::Error| parse_err(e.to_string()))?
        };
        case.validate().map_err(|e| match e {
            CaseError::Invalid { key, .. } => {
                let at = crate::model::ranges::locate(text, key)
                    .or_else(|| crate::model::ranges::locate(text, &legacy_spelling(key)?));
                CaseError::At {
                    path: origin.to_string(),
                    at,
                    inner: Box::new(e),
                }
            }
            e => e,
        })?;
        Ok((case, warnings))
    }

    /// The case with every default filled in: the grid and Re_lambda of the preset, the
    /// aggregate's N_p. Written out, it reads back as the same run (`gtab simulate --check`).
    pub fn resolved(&self) -> Case {
        let mut c = self.clone();
        c.flow.grid = Some(self.grid());
        c.turbulence.re_lambda = Some(self.re_lambda());
        c.output.vtk_every_tau_f = Some(self.output.vtk_interval(self.protocol.end_tau_f));
        let a = &self.aggregate;
        let packed_or_auto = a.file.is_none() && a.builtin.as_deref().is_none_or(|b| b == "auto");
        if packed_or_auto {
            c.aggregate.n_p = Some(a.particles());
        }
        c
    }

    /// Reads and validates a case file; relative paths inside it are taken from its folder.
    pub fn load(path: &Path) -> Result<Case, CaseError> {
        let text = std::fs::read_to_string(path).map_err(|e| CaseError::Io {
            path: path.display().to_string(),
            msg: e.to_string(),
        })?;
        let mut case = Case::from_toml(&text, &path.display().to_string())?;
        let base = path.parent().unwrap_or(Path::new("."));
        for p in [&mut case.turbulence.field, &mut case.aggregate.file]
            .into_iter()
            .flatten()
        {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        Ok(case)
    }

    /// The embedded default case.
    pub fn default_small() -> Case {
        Case::from_toml(DEFAULT_CASE, "<embedded default case>").expect("embedded case is valid")
    }

    /// Grid cells per side.
    pub fn grid(&self) -> usize {
        self.flow
            .grid
            .or(self.preset.map(|p| p.values().0))
            .unwrap_or(32)
    }

    /// Target Re_lambda.
    pub fn re_lambda(&self) -> f64 {
        self.turbulence
            .re_lambda
            .or(self.preset.map(|p| p.values().1))
            .unwrap_or(30.0)
    }

    /// Box side L, m.
    pub fn box_length(&self) -> f64 {
        self.flow.box_over_dp * self.particle.diameter
    }
}

/// The case-file key of a [`DemParams`] field set from the `[particle]` table.
pub(super) fn particle_key(name: &'static str) -> &'static str {
    match name {
        "restitution" => "particle.restitution",
        "friction" => "particle.friction",
        "real_stiffness" => "particle.real_stiffness",
        "stiffness_ratio" => "particle.stiffness_ratio",
        "stiffness" => "particle.stiffness_ratio",
        "collision_steps" => "particle.collision_steps",
        "skin_over_dp" => "particle.skin_over_dp",
        "hamaker" => "particle.hamaker",
        "surface_energy" => "particle.surface_energy",
        "youngs_modulus" => "particle.youngs_modulus",
        "poisson_ratio" => "particle.poisson_ratio",
        other => other,
    }
}

/// gamma = A / (24 pi delta^2) with delta = 0.165 nm (section 2.1).
pub fn surface_energy(hamaker: f64) -> f64 {
    crate::model::groups::surface_energy(hamaker, SURFACE_ENERGY_DISTANCE)
}

/// Ad = 2 gamma / (rho_p u_rms^2 d_p) (section 2.1), as the model computes it.
pub fn adhesion_number(hamaker: f64, rho_p: f64, u_rms: f64, d_p: f64) -> f64 {
    crate::model::groups::adhesion_number(surface_energy(hamaker), rho_p, u_rms, d_p)
}

/// The Hamaker constant giving adhesion number `ad` (inverse of [`adhesion_number`]).
pub fn hamaker_from_adhesion(ad: f64, rho_p: f64, u_rms: f64, d_p: f64) -> f64 {
    crate::model::groups::hamaker_from_adhesion(ad, rho_p, u_rms, d_p, SURFACE_ENERGY_DISTANCE)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_default_case_is_valid_small_and_cohesive() {
        let c = Case::default_small();
        assert_eq!(c.grid(), 32);
        assert_eq!(c.aggregate.particles(), 682);
        assert!(c.particle.adhesion_number.is_some() || c.particle.hamaker.is_some());
    }

    #[test]
    fn forcing_choice_and_its_epsilon_are_checked_together() {
        let ok = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[turbulence]\nforcing = \"epsilon\"\nepsilon = 8640\n",
            "c.toml",
        )
        .unwrap();
        assert_eq!(ok.turbulence.forcing, FlowForcing::Epsilon);
        assert_eq!(ok.turbulence.epsilon, Some(8640.0));
        let err = |t: &str| {
            Case::from_toml(
                &format!("[particle]\nhamaker = 1e-20\n[turbulence]\n{t}\n"),
                "c.toml",
            )
            .unwrap_err()
            .to_string()
        };
        let e = err("forcing = \"epsilon\"");
        assert!(
            e.contains("turbulence.epsilon") && e.contains("required"),
            "{e}"
        );
        let e = err("epsilon = 8640");
        assert!(
            e.contains("turbulence.epsilon") && e.contains("only with"),
            "{e}"
        );
        let e = err("forcing = \"epsilon\"\nepsilon = -1");
        assert!(e.contains("turbulence.epsilon") && e.contains("> 0"), "{e}");
        let e = err("forcing = \"hold\"");
        assert!(e.contains("re_lambda") && e.contains("none"), "{e}");
        let none = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[turbulence]\nforcing = \"none\"\n",
            "c.toml",
        )
        .unwrap();
        assert_eq!(
            crate::dns::run::fluid_params(&none).forcing.target,
            crate::dns::fluid::ForcingTarget::None
        );
    }

    #[test]
    fn unknown_keys_and_bad_values_are_named() {
        let e = Case::from_toml("[flow]\ngird = 32\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("gird") && e.contains("x.toml"), "{e}");
        let e = Case::from_toml(
            "preset = \"re30\"\n[particles]\nadhesion_number = 1.0\nrestitution = 1.5\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("particle.restitution") && e.contains("1.5") && e.contains("0 < e <= 1"),
            "{e}"
        );
        assert!(e.contains("x.toml, line 4, column 15"), "{e}");
        let e = Case::from_toml("[particle]\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("adhesion_number"), "{e}");
        let e = Case::from_toml("preset = \"re99\"\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("re99"), "{e}");
        let e = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[coupling]\ncoupled_rate_step = 2.5\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("coupling.coupled_rate_step") && e.contains("2.5") && e.contains("(0, 2)"),
            "{e}"
        );
        // each of these needs the exponential mean mode: refused without it, the error naming
        // the key and the mode, accepted with it
        let needs_exponential = |line: &str, key: &str| -> Case {
            let text = format!("[particle]\nhamaker = 1e-20\n[coupling]\n{line}\n");
            let e = Case::from_toml(&text, "x.toml").unwrap_err().to_string();
            assert!(e.contains(key) && e.contains("exponential"), "{e}");
            Case::from_toml(&format!("{text}mean_mode = \"exponential\"\n"), "x.toml").unwrap()
        };
        let c = needs_exponential(
            "balance_lambda = \"stencil_mass\"",
            "coupling.balance_lambda",
        );
        assert_eq!(
            c.coupling.balance_lambda,
            crate::dns::coupling::BalanceLambda::StencilMass
        );
        let c = needs_exponential("fluid_force_every = 8", "coupling.fluid_force_every");
        assert_eq!(c.coupling.fluid_force_every, 8);
        let e = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[coupling]\nfluid_sampling = \"midpoint\"\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("x.toml")
                && e.contains("fluid_sampling")
                && e.contains("midpoint")
                && e.contains("every_stage")
                && e.contains("step_start"),
            "{e}"
        );
        let e = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[flow]\ncfl_measure = \"max\"\n",
            "x.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("cfl_measure") && e.contains("pointwise") && e.contains("component_maxima"),
            "{e}"
        );
        let c = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[flow]\ncfl_measure = \"component_maxima\"\n",
            "x.toml",
        )
        .unwrap();
        assert_eq!(c.flow.cfl_measure, CflMeasure::ComponentMaxima);
    }

    #[test]
    fn the_particles_spelling_is_read_with_a_deprecation_message() {
        let old = "[particles]\nhamaker = 2e-20\nrestitution = 0.8\n";
        let new = "[particle]\nhamaker = 2e-20\nrestitution = 0.8\n";
        let (a, warnings) = Case::parse(old, "old.toml").unwrap();
        assert_eq!(warnings, vec![PARTICLES_DEPRECATED.to_string()]);
        assert!(PARTICLES_DEPRECATED.contains("[particle]"));
        let (b, none) = Case::parse(new, "new.toml").unwrap();
        assert!(none.is_empty(), "{none:?}");
        assert_eq!(a, b);
        assert_eq!(a.particle.hamaker, Some(2e-20));
        let e = Case::from_toml(&format!("{old}{new}"), "both.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("particle"), "{e}");
    }

    #[test]
    fn jkr_is_selectable_with_its_keys_and_their_defaults() {
        let c = Case::from_toml("[particle]\ncohesion = \"jkr\"\nhamaker = 1e-20\n", "j").unwrap();
        assert_eq!(c.particle.cohesion, Cohesion::Jkr);
        let p = c
            .particle
            .dem_params(c.particle.release_hamaker(1.0))
            .unwrap();
        assert_eq!(p.cohesion, Cohesion::Jkr);
        assert_eq!((p.hamaker, p.surface_energy), (1e-20, None));
        assert_eq!((p.youngs_modulus, p.poisson_ratio), (7e10, 0.25));
        assert_eq!(p.restitution, c.particle.restitution);
        // The surface energy alone is enough for JKR; its A follows from gamma = A/(24 pi delta^2).
        let c = Case::from_toml(
            "[particle]\ncohesion = \"jkr\"\nsurface_energy = 0.01\nyoungs_modulus = 5e9\npoisson_ratio = 0.3\n",
            "j",
        )
        .unwrap();
        let a = c.particle.release_hamaker(1.0);
        assert!((surface_energy(a) / 0.01 - 1.0).abs() < 1e-12, "{a}");
        let p = c.particle.dem_params(a).unwrap();
        assert_eq!(
            (p.surface_energy, p.youngs_modulus, p.poisson_ratio),
            (Some(0.01), 5e9, 0.3)
        );
        // Each law checks its own keys; the error names the case key and its line.
        let e = Case::from_toml(
            "[particle]\ncohesion = \"jkr\"\nadhesion_number = 1\npoisson_ratio = 0.7\n",
            "j.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("particle.poisson_ratio") && e.contains("0.7") && e.contains("line 4"),
            "{e}"
        );
        let e = Case::from_toml("[particle]\ncohesion = \"jkr\"\n", "j.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("surface_energy"), "{e}");
        let e = Case::from_toml(
            "[particle]\ncohesion = \"dmt\"\nhamaker = 1e-20\n",
            "j.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("dmt") && e.contains("jkr") && e.contains("gu"),
            "{e}"
        );
        // Without cohesion (or with A = 0) the DEM runs none.
        let c = Case::from_toml("[particle]\nhamaker = 0.0\n", "n").unwrap();
        assert_eq!(
            c.particle
                .dem_params(c.particle.release_hamaker(1.0))
                .unwrap()
                .cohesion,
            Cohesion::None
        );
    }

    #[test]
    fn the_resolved_case_reads_back_as_the_same_run() {
        let c = Case::default_small();
        let r = c.resolved();
        assert_eq!(
            (r.flow.grid, r.turbulence.re_lambda, r.aggregate.n_p),
            (Some(32), Some(30.0), None)
        );
        let back = Case::from_toml(&toml::to_string(&r).unwrap(), "r").unwrap();
        assert_eq!(back, r);
        assert_eq!((back.grid(), back.re_lambda()), (c.grid(), c.re_lambda()));
        let packed = Case::from_toml("[particle]\nhamaker = 1e-20\n", "p")
            .unwrap()
            .resolved();
        assert_eq!(packed.aggregate.n_p, Some(682));
    }

    #[test]
    fn the_earlier_flow_keys_are_read_into_fluid_and_turbulence_with_messages() {
        let old = "[flow]\ngrid = 16\nnu = 1.6e-5\nrho = 1.1\nre_lambda = 20\nforcing = \"epsilon\"\n\
                   epsilon = 100\nseed = 4\nturbulence = \"f.chk\"\n[particle]\nhamaker = 1e-20\n";
        let new = "[flow]\ngrid = 16\n[fluid]\nkinematic_viscosity = 1.6e-5\ndensity = 1.1\n\
                   [turbulence]\nre_lambda = 20\nforcing = \"epsilon\"\nepsilon = 100\nseed = 4\n\
                   field = \"f.chk\"\n[particle]\nhamaker = 1e-20\n";
        let (a, warnings) = Case::parse(old, "old.toml").unwrap();
        let (b, none) = Case::parse(new, "new.toml").unwrap();
        assert!(none.is_empty(), "{none:?}");
        assert_eq!(a, b);
        assert_eq!(warnings.len(), MOVED_KEYS.len(), "{warnings:?}");
        for (o, n) in MOVED_KEYS {
            assert!(warnings.contains(&moved_key_message(o, n)), "{o}");
        }
        assert_eq!(
            (b.fluid.kinematic_viscosity, b.fluid.density, b.re_lambda()),
            (1.6e-5, 1.1, 20.0)
        );
        assert_eq!(b.turbulence.field.as_deref(), Some(Path::new("f.chk")));
        // Both spellings at once is an error naming both; a bad old value is found on its line.
        let e = Case::from_toml(
            "[flow]\nnu = 1e-5\n[fluid]\nkinematic_viscosity = 1e-5\n[particle]\nhamaker = 1e-20\n",
            "both.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("flow.nu")
                && e.contains("fluid.kinematic_viscosity")
                && e.contains("both.toml"),
            "{e}"
        );
        let e = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[flow]\nrho = -1\n",
            "bad.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("fluid.density") && e.contains("bad.toml, line 4"),
            "{e}"
        );
    }

    #[test]
    fn presets_and_aggregate_sizes() {
        let c = Case::from_toml(
            "preset = \"re64\"\n[particle]\nhamaker = 1e-20\n[aggregate]\ndiameter_over_dp = 20\n",
            "x",
        )
        .unwrap();
        assert_eq!(c.grid(), 128);
        assert_eq!(c.re_lambda(), 64.0);
        assert_eq!(c.aggregate.particles(), 5484);
        assert!((c.box_length() - 8e-3).abs() < 1e-15);
    }

    #[test]
    fn adhesion_number_round_trip() {
        let a = hamaker_from_adhesion(0.3, 2650.0, 2.4, 20e-6);
        let ad = adhesion_number(a, 2650.0, 2.4, 20e-6);
        assert!((ad - 0.3).abs() < 1e-12);
    }

    #[test]
    fn auto_builtin_aggregate_follows_the_size() {
        let agg = |d: f64| AggregateSection {
            diameter_over_dp: d,
            builtin: Some("auto".into()),
            ..Default::default()
        };
        let n_of = |t: &str| t.matches("\"x\"").count().max(t.matches('[').count());
        let t10 = agg(10.0).builtin_text().expect("D = 10 d_p is built in");
        let t20 = agg(20.0).builtin_text().expect("D = 20 d_p is built in");
        assert!(n_of(t20) > 5 * n_of(t10));
        assert_eq!(agg(15.0).builtin_text(), None, "other sizes are packed");
        let named = AggregateSection {
            builtin: Some("d20_n5484".into()),
            ..Default::default()
        };
        assert_eq!(named.builtin_text(), Some(t20));
        let e = Case::from_toml(
            "[particle]\nhamaker = 1e-20\n[aggregate]\nbuiltin = \"big\"\n",
            "x",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("auto"), "{e}");
    }
}
