//! The state of a coupled run: the fluid, the particles and the run record (phase, release,
//! samples, counters), everything a checkpoint holds.

use super::output::Sample;
use crate::dns::dem::ParticleSet;
use crate::dns::fluid::FluidState;

/// Phase of the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Aggregate held, flow adjusting.
    Hold,
    /// Particles free.
    Released,
    /// End reached.
    Done,
}

/// How N_c is measured once resolved at release.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeasureUsed {
    /// alpha < threshold region.
    Alpha,
    /// Largest particle cluster.
    Cluster,
}

/// Everything about the run besides the fluid and particle states (checkpointed).
#[derive(Debug, Clone, PartialEq)]
pub struct RunRecord {
    /// Phase.
    pub phase: Phase,
    /// Fluid time when the hold began, s.
    pub hold_start: f64,
    /// Fluid time of release, s (NaN before).
    pub release_time: f64,
    /// Hamaker constant used after release, J (NaN before).
    pub hamaker: f64,
    /// tau_f at release, s.
    pub tau_f0: f64,
    /// N_c measure.
    pub measure: MeasureUsed,
    /// Samples after release.
    pub samples: Vec<Sample>,
    /// Fluid steps.
    pub steps: u64,
    /// Particle sub-steps.
    pub substeps: u64,
    /// Wall time by part, s (fluid, coupling, particles) and in total.
    pub wall: [f64; 4],
    /// Whether the hold was seeded from a saved field.
    pub from_field: bool,
    /// Checkpoints written (the fluid file alternates with its parity).
    pub checkpoints: u64,
}

/// The caller-owned state of a coupled run.
#[derive(Debug, Clone)]
pub struct CoupledState {
    /// The gas phase.
    pub fluid: FluidState,
    /// The particles.
    pub particles: ParticleSet,
    /// The run record.
    pub record: RunRecord,
}
