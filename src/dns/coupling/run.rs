//! The coupled deagglomeration run (sections 2.1 and 3): set-up, hold, release, diagnostics
//! every fluid step, outcome, outputs and checkpoints.
//!
//! Protocol:
//! 1. The flow: a saved turbulence field (`flow.turbulence`) or a seeded random solenoidal field
//!    with the estimated stationary energy (forcing (2.3) towards the target Re_lambda).
//! 2. The aggregate: loaded (`aggregate.file`) or made by centripetal packing (`dem::packing`),
//!    its centre of mass placed at the box centre, all particles held.
//! 3. Hold: the two-way coupled flow evolves around the fixed aggregate for `hold_eddy_times`
//!    large-eddy times k/epsilon (measured as it goes; `hold_eddy_times_from_field` from a saved
//!    field); with `release = "surface_stress"` the hold goes on until the surface stress is within
//!    `release_tolerance` of the domain stress 3 rho u_rms^2 (section 3.2), at most
//!    `release_max_eddy_times` more.
//! 4. Release (t = 0): the Hamaker constant is fixed (from Ad with the u_rms measured now, if Ad
//!    is given), the particles are freed, N_c0 is measured.
//! 5. Run until t = `end_tau_f` tau_f (tau_f at release) or N_c <= `stop_fraction` N_c0.
//!
//! Checkpoints (every `checkpoint_every` fluid steps, atomically): DIR/checkpoint.bin (this
//! module's versioned binary: the run record, the particles, the samples) and the fluid state in
//! DIR/checkpoint_fluid_{0,1}.bin alternately (`FluidState::save`); checkpoint.bin is written last
//! and names the fluid file it goes with, so a crash at any point leaves a consistent pair.
//! From version 3 each sample also holds the slip by depth, and checkpoint.bin ends with the
//! CRC-32 of the fluid file it names and the CRC-32 of its own bytes before it, both checked on
//! load: a damaged byte in either file is an error, not a silently different run. Versions 1
//! and 2 (no checksums) are still read.

use super::case::{
    Case, ClumpMeasure, ReleaseRule, ReleaseStress, adhesion_number, hamaker_from_adhesion,
    surface_energy,
};
use super::diagnostics::{self, clump_members, clusters, gyration_radius, unwrap};
use super::outcome::{self, Outcome};
use super::output::{self, RunResult, Sample};
use super::projection::ProjectedField;
use super::step::{CoupledStepper, CouplingError, StepTimes};
use super::transfer::{Staggering, Stencil};
use super::vtk::Collection;
use crate::dns::dem::morphology::clusters_bonds;
use crate::dns::dem::neighbour::Domain;
use crate::dns::dem::packing::{Aggregate, PackParams, pack};
use crate::dns::dem::{DemParams, ParticleSet};
use crate::dns::fluid::{
    FlowStats, FluidParams, FluidSolver, FluidState, ForcingParams, ForcingTarget, Grid,
};
use crate::util::atomic::write_atomic;
use crate::util::progress::Progress;
use std::path::{Path, PathBuf};
use std::time::Instant;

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

const MAGIC: &[u8; 8] = b"GTABCPL\0";
/// Version of checkpoint.bin.
pub const CHECKPOINT_VERSION: u32 = 3;

struct Writer(Vec<u8>);
impl Writer {
    fn f(&mut self, x: f64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn u(&mut self, x: u64) {
        self.0.extend_from_slice(&x.to_le_bytes());
    }
    fn v3(&mut self, v: &[[f64; 3]]) {
        self.u(v.len() as u64);
        for x in v {
            for c in x {
                self.f(*c);
            }
        }
    }
    fn vf(&mut self, v: &[f64]) {
        self.u(v.len() as u64);
        for x in v {
            self.f(*x);
        }
    }
}

struct Reader<'a> {
    b: &'a [u8],
    pos: usize,
    path: String,
}
impl Reader<'_> {
    fn err(&self, what: &str) -> CouplingError {
        CouplingError::Io {
            path: self.path.clone(),
            msg: format!("damaged checkpoint: {what} at byte {}", self.pos),
        }
    }
    fn u(&mut self) -> Result<u64, CouplingError> {
        let s = self
            .b
            .get(self.pos..self.pos + 8)
            .ok_or_else(|| self.err("truncated"))?;
        self.pos += 8;
        Ok(u64::from_le_bytes(s.try_into().expect("8 bytes")))
    }
    fn f(&mut self) -> Result<f64, CouplingError> {
        Ok(f64::from_bits(self.u()?))
    }
    fn len(&mut self) -> Result<usize, CouplingError> {
        let n = self.u()? as usize;
        if n > self.b.len() {
            return Err(self.err("impossible length"));
        }
        Ok(n)
    }
    fn v3(&mut self) -> Result<Vec<[f64; 3]>, CouplingError> {
        let n = self.len()?;
        (0..n)
            .map(|_| Ok([self.f()?, self.f()?, self.f()?]))
            .collect()
    }
    fn vf(&mut self) -> Result<Vec<f64>, CouplingError> {
        let n = self.len()?;
        (0..n).map(|_| self.f()).collect()
    }
}

fn io_err(path: &Path, e: impl std::fmt::Display) -> CouplingError {
    CouplingError::Io {
        path: path.display().to_string(),
        msg: e.to_string(),
    }
}

impl CoupledState {
    /// Writes the checkpoint pair into `dir` (see the module docs).
    pub fn save_checkpoint(&self, dir: &Path) -> Result<(), CouplingError> {
        write_files(self.checkpoint_files(dir))
    }

    /// The files of [`Self::save_checkpoint`] and their bytes, in the order to write them (the
    /// fluid state of this parity, then the record that names it).
    pub fn checkpoint_files(&self, dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
        let parity = self.record.checkpoints % 2;
        let fluid_path = dir.join(format!("checkpoint_fluid_{parity}.bin"));
        let fluid = self.fluid.checkpoint_bytes();
        let r = &self.record;
        let mut w = Writer(Vec::new());
        w.0.extend_from_slice(MAGIC);
        w.0.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        w.u(parity);
        w.u(self.fluid.step);
        w.u(match r.phase {
            Phase::Hold => 0,
            Phase::Released => 1,
            Phase::Done => 2,
        });
        w.u(match r.measure {
            MeasureUsed::Alpha => 0,
            MeasureUsed::Cluster => 1,
        });
        w.u(r.from_field as u64);
        for x in [r.hold_start, r.release_time, r.hamaker, r.tau_f0] {
            w.f(x);
        }
        w.u(r.steps);
        w.u(r.substeps);
        w.u(r.checkpoints);
        for x in r.wall {
            w.f(x);
        }
        let p = &self.particles;
        w.v3(&p.pos);
        w.v3(&p.vel);
        w.v3(&p.omega);
        w.u(p.held.len() as u64);
        for h in &p.held {
            w.u(*h as u64);
        }
        w.vf(&p.diameter);
        w.vf(&p.mass);
        w.vf(&p.inertia);
        w.u(r.samples.len() as u64);
        for s in &r.samples {
            for x in [
                s.t,
                s.t_over_tau_f,
                s.r_g_over_dp,
                s.d_f,
                s.surface_stress,
                s.re_lambda,
                s.u_rms,
                s.epsilon,
                s.domain_stress,
                s.granular_temperature,
                s.shell_stress,
                s.slip_surface,
                s.slip_interior,
            ] {
                w.f(x);
            }
            w.u(s.n_c as u64);
            w.u(s.largest_cluster as u64);
        }
        w.0.extend_from_slice(&crc32fast::hash(&fluid).to_le_bytes());
        let own = crc32fast::hash(&w.0);
        w.0.extend_from_slice(&own.to_le_bytes());
        vec![(fluid_path, fluid), (dir.join("checkpoint.bin"), w.0)]
    }

    /// Reads the checkpoint pair from `dir`.
    pub fn load_checkpoint(dir: &Path) -> Result<CoupledState, CouplingError> {
        let path = dir.join("checkpoint.bin");
        let b = std::fs::read(&path).map_err(|e| io_err(&path, e))?;
        if b.len() < 12 || &b[..8] != MAGIC {
            return Err(io_err(&path, "not a gtab coupled checkpoint (bad magic)"));
        }
        let version = u32::from_le_bytes(b[8..12].try_into().expect("4 bytes"));
        // Version 1 lacks the shell stress of each sample, versions 1 and 2 the checksums and the
        // slip by depth.
        if !(1..=CHECKPOINT_VERSION).contains(&version) {
            return Err(io_err(
                &path,
                format!("version {version}, this build reads 1 to {CHECKPOINT_VERSION}"),
            ));
        }
        let mut fluid_crc = None;
        let payload: &[u8] = if version >= 3 {
            if b.len() < 20 {
                return Err(io_err(&path, "damaged checkpoint: truncated"));
            }
            let (body, tail) = b.split_at(b.len() - 4);
            let own = u32::from_le_bytes(tail.try_into().expect("4 bytes"));
            if crc32fast::hash(body) != own {
                return Err(io_err(
                    &path,
                    "damaged checkpoint: its checksum does not match its contents",
                ));
            }
            let (body, f) = body.split_at(body.len() - 4);
            fluid_crc = Some(u32::from_le_bytes(f.try_into().expect("4 bytes")));
            body
        } else {
            &b
        };
        let mut rd = Reader {
            b: payload,
            pos: 0,
            path: path.display().to_string(),
        };
        let per_sample = match version {
            1 => 10,
            2 => 11,
            _ => 13,
        };
        rd.pos = 12;
        let parity = rd.u()?;
        let fluid_step = rd.u()?;
        let phase = match rd.u()? {
            0 => Phase::Hold,
            1 => Phase::Released,
            2 => Phase::Done,
            _ => return Err(rd.err("phase")),
        };
        let measure = if rd.u()? == 0 {
            MeasureUsed::Alpha
        } else {
            MeasureUsed::Cluster
        };
        let from_field = rd.u()? != 0;
        let (hold_start, release_time, hamaker, tau_f0) = (rd.f()?, rd.f()?, rd.f()?, rd.f()?);
        let steps = rd.u()?;
        let substeps = rd.u()?;
        let checkpoints = rd.u()?;
        let wall = [rd.f()?, rd.f()?, rd.f()?, rd.f()?];
        let pos = rd.v3()?;
        let vel = rd.v3()?;
        let omega = rd.v3()?;
        let nh = rd.len()?;
        let mut held = Vec::with_capacity(nh);
        for _ in 0..nh {
            held.push(rd.u()? != 0);
        }
        let diameter = rd.vf()?;
        let mass = rd.vf()?;
        let inertia = rd.vf()?;
        let ns = rd.len()?;
        let mut samples = Vec::with_capacity(ns);
        for _ in 0..ns {
            let v: Vec<f64> = (0..per_sample).map(|_| rd.f()).collect::<Result<_, _>>()?;
            let n_c = rd.u()? as usize;
            let largest_cluster = rd.u()? as usize;
            samples.push(Sample {
                t: v[0],
                t_over_tau_f: v[1],
                n_c,
                r_g_over_dp: v[2],
                d_f: v[3],
                surface_stress: v[4],
                largest_cluster,
                re_lambda: v[5],
                u_rms: v[6],
                epsilon: v[7],
                domain_stress: v[8],
                granular_temperature: v[9],
                shell_stress: v.get(10).copied().unwrap_or(f64::NAN),
                slip_surface: v.get(11).copied().unwrap_or(f64::NAN),
                slip_interior: v.get(12).copied().unwrap_or(f64::NAN),
            });
        }
        let fluid_path = dir.join(format!("checkpoint_fluid_{parity}.bin"));
        if let Some(expected) = fluid_crc {
            let bytes = std::fs::read(&fluid_path).map_err(|e| io_err(&fluid_path, e))?;
            if crc32fast::hash(&bytes) != expected {
                return Err(io_err(
                    &fluid_path,
                    "damaged checkpoint: its checksum does not match the one checkpoint.bin \
                     holds for it",
                ));
            }
        }
        let fluid = FluidState::load(&fluid_path)?;
        if fluid.step != fluid_step {
            return Err(io_err(
                &fluid_path,
                format!(
                    "fluid step {} but checkpoint.bin expects {fluid_step}",
                    fluid.step
                ),
            ));
        }
        let particles = ParticleSet {
            pos,
            vel,
            omega,
            held,
            diameter,
            mass,
            inertia,
        };
        particles.validate()?;
        Ok(CoupledState {
            fluid,
            particles,
            record: RunRecord {
                phase,
                hold_start,
                release_time,
                hamaker,
                tau_f0,
                measure,
                samples,
                steps,
                substeps,
                wall,
                from_field,
                checkpoints: checkpoints + 1,
            },
        })
    }
}

/// The fluid parameters of a case.
pub fn fluid_params(case: &Case) -> FluidParams {
    FluidParams {
        nu: case.flow.nu,
        rho: case.flow.rho,
        cfl: case.flow.cfl,
        cfl_measure: case.flow.cfl_measure,
        forcing: ForcingParams {
            target: ForcingTarget::ReLambda(case.re_lambda()),
            ..ForcingParams::default()
        },
        ..FluidParams::default()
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
    let (mut fluid, from_field) = match &case.flow.turbulence {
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
            crate::dns::fluid::spinup::initial_state(&mut stepper.fluid, case.flow.seed, 2.0),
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
    /// rho <|u'|^2> over the shell of cells around the clump ([`diagnostics::shell_stress`]), Pa.
    pub shell_stress: f64,
    /// Granular temperature about the clump's mean velocity, m^2/s^2.
    pub granular_temperature: f64,
    /// Mean slip of the surface and interior particles ([`diagnostics::slip_by_depth`]), m/s.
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
    let (labels, largest) = clusters(&particles.pos, case.diagnostics.link_over_dp * d_p, Some(l));
    let members = match which {
        MeasureUsed::Alpha => clump_members(
            alpha,
            n,
            dx,
            case.diagnostics.alpha_threshold,
            &particles.pos,
        ),
        MeasureUsed::Cluster => {
            let mut size = vec![0usize; labels.iter().copied().max().map_or(0, |m| m + 1)];
            for &c in &labels {
                size[c] += 1;
            }
            let best = (0..size.len()).max_by(|&a, &b| size[a].cmp(&size[b]).then(b.cmp(&a)));
            match best {
                Some(b) => (0..particles.len()).filter(|&i| labels[i] == b).collect(),
                None => Vec::new(),
            }
        }
    };
    let x = unwrap(&particles.pos, &members, l);
    let rg = gyration_radius(&x);
    let d_f = diagnostics::fractal_dimension(members.len(), rg, d_p).unwrap_or(f64::NAN);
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
    let stress = diagnostics::surface_stress(case.flow.rho, &at, umean);
    let vel: Vec<[f64; 3]> = members.iter().map(|&i| particles.vel[i]).collect();
    let slip =
        diagnostics::slip_by_depth(&x, &at, &vel, case.diagnostics.surface_depth_over_dp * d_p);
    // shell stress about the clump's centre of mass (the unwrapped positions' mean, back in the box)
    let shell = if x.is_empty() || !rg.is_finite() {
        f64::NAN
    } else {
        let m = x.len() as f64;
        let centre: [f64; 3] =
            std::array::from_fn(|d| (x.iter().map(|p| p[d]).sum::<f64>() / m).rem_euclid(l));
        diagnostics::shell_stress(
            case.flow.rho,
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
        largest_cluster: largest,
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
            let m_alpha = measure(case, fluid, alpha, particles, MeasureUsed::Alpha).members;
            if 2 * m_alpha.len() >= particles.len() {
                MeasureUsed::Alpha
            } else {
                MeasureUsed::Cluster
            }
        }
    }
}

/// Options of [`run`].
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Output folder.
    pub out: PathBuf,
    /// Continue from DIR/checkpoint.bin.
    pub restart: bool,
    /// Stop after this many fluid steps of this call (tests of restart); None = no limit.
    pub max_steps: Option<u64>,
}

/// Runs a case to its end, writing the outputs into `opts.out`; returns result.json's contents
/// (None when `max_steps` stopped it first).
pub fn run(
    case: &Case,
    opts: &RunOptions,
    progress: &mut dyn Progress,
) -> Result<Option<RunResult>, CouplingError> {
    let start = Instant::now();
    // Every input is checked before the first write.
    let grid = Grid::new(case.grid(), case.box_length())?;
    let fluid_solver = FluidSolver::new(&grid, &fluid_params(case))?;
    let checkpoint = opts.out.join("checkpoint.bin");
    if opts.restart && !checkpoint.exists() {
        return Err(io_err(
            &checkpoint,
            "restart asked for, but there is no checkpoint to continue from (run without \
             restart to start afresh)",
        ));
    }
    if !opts.restart {
        load_aggregate(case)?;
    }
    std::fs::create_dir_all(&opts.out).map_err(|e| io_err(&opts.out, e))?;
    let mut stepper = CoupledStepper::new(case, fluid_solver);
    let mut st = if opts.restart {
        let mut st = CoupledState::load_checkpoint(&opts.out)?;
        reopen_if_extended(case, &mut st);
        st
    } else {
        initial_state(case, &mut stepper, progress)?
    };
    if st.record.phase != Phase::Hold {
        stepper.set_particle_params(particle_params(case, st.record.hamaker)?);
    }
    let wall0 = st.record.wall;
    let mut wall = StepTimes::default();
    let mut diag_alpha = ProjectedField::new(grid.cells(), 1.0);
    let rho = case.flow.rho;
    let end_tau_f = case.protocol.end_tau_f;
    match st.record.phase {
        Phase::Hold => progress.phase("hold", hold_length(case, &st), "eddy times"),
        _ => progress.phase("released", end_tau_f, "tau_f"),
    }
    let mut steps_this_call = 0u64;
    let mut writer = CheckpointWriter::default();
    // The VTK frames so far: a restart lists the earlier ones again (and replaces those it
    // writes anew), a fresh run starts its own collection.
    let mut frames = if opts.restart {
        Collection::load(&opts.out.join(PVD_NAME))
    } else {
        Collection::default()
    };
    while st.record.phase != Phase::Done {
        if let Some(m) = opts.max_steps
            && steps_this_call >= m
        {
            break;
        }
        let released = st.record.phase == Phase::Released;
        let rep = stepper.step(&mut st.fluid, &mut st.particles, released)?;
        st.record.steps += 1;
        progress.steps(st.record.steps);
        st.record.substeps += rep.substeps;
        steps_this_call += 1;
        wall.fluid += rep.times.fluid;
        wall.coupling += rep.times.coupling;
        wall.particles += rep.times.particles;
        let tdiag = Instant::now();
        let stats =
            FlowStats::from_k_epsilon(&grid, case.flow.nu, rep.fluid.tke, rep.fluid.epsilon);
        if !(stats.tke.is_finite() && stats.epsilon.is_finite()) {
            return Err(CouplingError::Failure(format!(
                "non-finite kinetic energy or dissipation at t = {:e} s (step {})",
                st.fluid.time, st.fluid.step
            )));
        }
        let alpha: &[f64] = if case.coupling.two_way {
            &st.fluid.alpha
        } else {
            stepper.volume_fraction_into(&st.particles, &mut diag_alpha);
            diag_alpha.as_slice()
        };
        let domain_stress = 3.0 * rho * stats.u_rms * stats.u_rms;
        match st.record.phase {
            Phase::Hold => {
                let eddy = stats.tke / stats.epsilon.max(1e-300);
                let held_for = st.fluid.time - st.record.hold_start;
                let hold = if st.record.from_field {
                    case.protocol.hold_eddy_times_from_field
                } else {
                    case.protocol.hold_eddy_times
                } * eddy;
                let mut release = false;
                if held_for >= hold {
                    release = match case.protocol.release {
                        ReleaseRule::AfterHold => true,
                        ReleaseRule::SurfaceStress => {
                            let c = measure(
                                case,
                                &st.fluid,
                                alpha,
                                &st.particles,
                                MeasureUsed::Cluster,
                            );
                            let s = match case.protocol.release_stress {
                                ReleaseStress::Shell => c.shell_stress,
                                ReleaseStress::Particles => c.surface_stress,
                            };
                            (s / domain_stress - 1.0).abs() <= case.protocol.release_tolerance
                                || held_for >= hold + case.protocol.release_max_eddy_times * eddy
                        }
                    };
                }
                progress.update(
                    held_for / eddy,
                    &format!(
                        "held {:.2} of {:.2} eddy times{}",
                        held_for / eddy,
                        hold / eddy,
                        if case.protocol.release == ReleaseRule::SurfaceStress {
                            ", then until the surface stress matches the domain's"
                        } else {
                            ""
                        }
                    ),
                );
                if release {
                    let a = release_hamaker(case, stats.u_rms);
                    stepper.set_particle_params(particle_params(case, a)?);
                    st.particles.held.iter_mut().for_each(|h| *h = false);
                    st.record.hamaker = a;
                    st.record.release_time = st.fluid.time;
                    st.record.tau_f0 = stats.tau_f;
                    st.record.phase = Phase::Released;
                    st.record.measure = resolve_measure(case, &st.fluid, alpha, &st.particles);
                    let s = sample(case, &st, alpha, &stats, domain_stress);
                    st.record.samples.push(s);
                    progress.phase("released", end_tau_f, "tau_f");
                    if case.output.vtk_interval(case.protocol.end_tau_f) > 0.0 {
                        write_vtk(&opts.out, case, &st, alpha, &stepper, &mut frames)?;
                    }
                }
            }
            Phase::Released => {
                let s = sample(case, &st, alpha, &stats, domain_stress);
                let n0 = st.record.samples.first().map_or(0, |s| s.n_c);
                st.record.samples.push(s);
                if finished(case, n0, &s) {
                    st.record.phase = Phase::Done;
                }
                let (done, message) = released_progress(case, n0, &s);
                progress.update(done, &message);
                if vtk_frame_due(case, &st) {
                    write_vtk(&opts.out, case, &st, alpha, &stepper, &mut frames)?;
                }
            }
            Phase::Done => {}
        }
        wall.coupling += tdiag.elapsed().as_secs_f64();
        st.record.wall = [
            wall0[0] + wall.fluid,
            wall0[1] + wall.coupling,
            wall0[2] + wall.particles,
            wall0[3] + start.elapsed().as_secs_f64(),
        ];
        if st.record.steps % case.output.checkpoint_every == 0 || st.record.phase == Phase::Done {
            stepper.reset_particles();
            writer.submit(st.checkpoint_files(&opts.out))?;
            st.record.checkpoints += 1;
        }
    }
    progress.finish();
    writer.wait()?;
    if st.record.phase != Phase::Done {
        if st.record.steps % case.output.checkpoint_every != 0 {
            stepper.reset_particles();
            st.save_checkpoint(&opts.out)?;
        }
        return Ok(None);
    }
    let result = result_of(case, &st);
    let ts = opts.out.join("timeseries.csv");
    write_atomic(&ts, output::timeseries_csv(&st.record.samples).as_bytes())
        .map_err(|e| io_err(&ts, e))?;
    let rj = opts.out.join("result.json");
    output::write_result(&rj, &result).map_err(|e| io_err(&rj, e))?;
    Ok(Some(result))
}

/// A finished run restarted with a later `protocol.end_tau_f` (or a lower `stop_fraction`)
/// goes on from its last state: the phase is judged again by the case's rules, exactly as the
/// step loop judges it, so the extended run ends as one run to the later end would (its last
/// checkpoint is the state after its last step).
fn reopen_if_extended(case: &Case, st: &mut CoupledState) {
    if st.record.phase != Phase::Done {
        return;
    }
    let (Some(first), Some(last)) = (st.record.samples.first(), st.record.samples.last()) else {
        return;
    };
    if !finished(case, first.n_c, last) {
        st.record.phase = Phase::Released;
    }
}

/// Length of the hold in eddy times k/epsilon: the case's hold, plus the longest extra wait of
/// the surface-stress rule.
fn hold_length(case: &Case, st: &CoupledState) -> f64 {
    let p = &case.protocol;
    let hold = if st.record.from_field {
        p.hold_eddy_times_from_field
    } else {
        p.hold_eddy_times
    };
    match p.release {
        ReleaseRule::AfterHold => hold,
        ReleaseRule::SurfaceStress => hold + p.release_max_eddy_times,
    }
}

/// Progress after release, in tau_f of `protocol.end_tau_f`, and its message. The run stops at
/// the end time or once N_c falls to `stop_fraction` of `n0`, whichever comes first: the
/// progress is the further of t / tau_f and the fall of N_c towards its stop, as a fraction of
/// the end time.
fn released_progress(case: &Case, n0: usize, s: &Sample) -> (f64, String) {
    let end = case.protocol.end_tau_f;
    let stop = case.protocol.stop_fraction * n0 as f64;
    let by_time = s.t_over_tau_f.min(end);
    let mut message = format!("t = {:.1} of {end} tau_f, N_c = {}", s.t_over_tau_f, s.n_c);
    let mut done = by_time;
    if case.protocol.stop_fraction > 0.0 && (n0 as f64) > stop {
        let fall = ((n0 as f64 - s.n_c as f64) / (n0 as f64 - stop)).clamp(0.0, 1.0);
        done = done.max(fall * end);
        message.push_str(&format!(" (stop at {})", stop.floor() as usize));
    }
    message.push_str(&format!(", largest cluster {}", s.largest_cluster));
    (done, message)
}

/// Whether the run ends at sample `s`: the end time is reached, or N_c has fallen to
/// `stop_fraction` of `n0`, the N_c at release.
fn finished(case: &Case, n0: usize, s: &Sample) -> bool {
    let gone = case.protocol.stop_fraction > 0.0
        && (s.n_c as f64) <= case.protocol.stop_fraction * n0 as f64;
    s.t_over_tau_f >= case.protocol.end_tau_f || gone
}

/// Writes each file atomically, in order.
fn write_files(files: Vec<(PathBuf, Vec<u8>)>) -> Result<(), CouplingError> {
    for (path, bytes) in files {
        write_atomic(&path, &bytes).map_err(|e| io_err(&path, e))?;
    }
    Ok(())
}

/// Writes checkpoints on a thread of its own while the run goes on: a 128^3 checkpoint is
/// 134 MB, and its write and fsync took ~0.5-0.8 s of the run's thread. One write at a time:
/// the next checkpoint (the other parity) waits for the last, so the pair on disk is always
/// whole, as with a write in place; a failed write stops the run at the next checkpoint or at
/// its end. Dropped, it waits for the write in flight.
#[derive(Default)]
struct CheckpointWriter {
    pending: Option<std::thread::JoinHandle<Result<(), CouplingError>>>,
}

impl CheckpointWriter {
    /// Waits for the write in flight, if any.
    fn wait(&mut self) -> Result<(), CouplingError> {
        match self.pending.take() {
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(CouplingError::Failure("checkpoint writer panicked".into()))
            }),
            None => Ok(()),
        }
    }

    /// Starts writing `files` once the last write is done.
    fn submit(&mut self, files: Vec<(PathBuf, Vec<u8>)>) -> Result<(), CouplingError> {
        self.wait()?;
        self.pending = Some(std::thread::spawn(move || write_files(files)));
        Ok(())
    }
}

impl Drop for CheckpointWriter {
    fn drop(&mut self) {
        let _ = self.wait();
    }
}

fn sample(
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

/// The collection of a run's VTK frames, in the output folder.
pub const PVD_NAME: &str = "run.pvd";

/// Whether the sample just taken (after release) starts a VTK frame: it is the first sample at
/// or past a multiple of the frame interval ([`super::case::OutputSection::vtk_interval`], t / tau_f), or the deprecated
/// `output.vtk_every` divides the step count. Decided from the samples alone, so a restarted
/// run writes the frames an unbroken one would.
fn vtk_frame_due(case: &Case, st: &CoupledState) -> bool {
    let every = case.output.vtk_every;
    if every > 0 && st.record.steps % every == 0 {
        return true;
    }
    let e = case.output.vtk_interval(case.protocol.end_tau_f);
    let s = &st.record.samples;
    if e <= 0.0 || s.len() < 2 {
        return false;
    }
    let (prev, now) = (s[s.len() - 2].t_over_tau_f, s[s.len() - 1].t_over_tau_f);
    (now / e).floor() > (prev / e).floor()
}

/// Writes the VTK frame of this step (fields and particles, [`output::write_fields_vti`] and
/// [`output::write_particles_vtu`]) at the time since release, and the collection with it.
fn write_vtk(
    dir: &Path,
    case: &Case,
    st: &CoupledState,
    alpha: &[f64],
    stepper: &CoupledStepper,
    frames: &mut Collection,
) -> Result<(), CouplingError> {
    let k = st.record.steps;
    let t = st.fluid.time - st.record.release_time;
    let g = st.fluid.grid;
    let fname = format!("fields_{k:08}.vti");
    let fp = dir.join(&fname);
    output::write_fields_vti(
        &fp,
        t,
        &output::FluidFrame {
            n: g.n,
            dx: g.dx(),
            velocity: [&st.fluid.u, &st.fluid.v, &st.fluid.w],
            pressure: &st.fluid.p,
            alpha,
            f_inter: stepper.interphase_source(),
        },
    )
    .map_err(|e| io_err(&fp, e))?;
    let p = &st.particles;
    let d_p = case.particle.diameter;
    let (labels, _) = clusters(&p.pos, case.diagnostics.link_over_dp * d_p, Some(g.l));
    let cluster_id: Vec<i32> = labels.iter().map(|&l| l as i32).collect();
    let mut coordination = vec![0i32; p.len()];
    for b in clusters_bonds(p, 1e-3, Domain::Periodic(g.l)) {
        coordination[b[0] as usize] += 1;
        coordination[b[1] as usize] += 1;
    }
    let mut in_aggregate = vec![0u8; p.len()];
    for i in measure(case, &st.fluid, alpha, p, st.record.measure).members {
        in_aggregate[i] = 1;
    }
    let pname = format!("particles_{k:08}.vtu");
    let pp = dir.join(&pname);
    output::write_particles_vtu(
        &pp,
        t,
        &output::ParticleFrame {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            diameter: &p.diameter,
            cluster_id: &cluster_id,
            coordination_number: &coordination,
            in_aggregate: &in_aggregate,
        },
    )
    .map_err(|e| io_err(&pp, e))?;
    frames.insert(k, 0, t, fname);
    frames.insert(k, 1, t, pname);
    let pvd = dir.join(PVD_NAME);
    frames.write(&pvd).map_err(|e| io_err(&pvd, e))
}

/// result.json of a finished run.
pub fn result_of(case: &Case, st: &CoupledState) -> RunResult {
    let s = &st.record.samples;
    let m = s.len().max(1) as f64;
    let u_rms = s.iter().map(|x| x.u_rms).sum::<f64>() / m;
    let eps = s.iter().map(|x| x.epsilon).sum::<f64>() / m;
    let re_lambda = s.iter().map(|x| x.re_lambda).sum::<f64>() / m;
    let nu = case.flow.nu;
    let eta = (nu * nu * nu / eps).powf(0.25);
    let tau_f = (nu / eps).sqrt();
    let p = &case.particle;
    let tau_p = super::drag::response_time(p.density, p.diameter, case.flow.rho, nu);
    let series: Vec<(f64, usize)> = s.iter().map(|x| (x.t, x.n_c)).collect();
    let o: Outcome = outcome::analyse(&series, tau_f, &case.diagnostics.outcome);
    let ad = adhesion_number(st.record.hamaker, p.density, u_rms, p.diameter);
    let d_agg = case.aggregate.diameter_over_dp * p.diameter;
    let n_p = st.particles.len();
    // Theta: mean over samples from release up to the first breakup (or the end)
    let t_stop = o.t_first_drop.unwrap_or(f64::INFINITY);
    let th: Vec<f64> = s
        .iter()
        .filter(|x| x.t < t_stop)
        .map(|x| x.granular_temperature)
        .collect();
    let granular_temperature = (!th.is_empty()).then(|| th.iter().sum::<f64>() / th.len() as f64);
    RunResult {
        outcome: o.kind.as_str().into(),
        t_br: o.t_br,
        t_br_over_tau_f: o.t_br.map(|t| t / tau_f),
        breakup_rate: o.breakup_rate,
        breakup_rate_tau_p: o.breakup_rate * tau_p,
        re_lambda,
        u_rms,
        eta,
        tau_f,
        tau_p,
        ad,
        // Ad_eta = gamma/(rho_p u_rms^2 eta) = Ad d_p/(2 eta), the model's definition.
        ad_eta: crate::model::groups::adhesion_number_eta(
            surface_energy(st.record.hamaker),
            p.density,
            u_rms,
            eta,
        ),
        re_d: u_rms * d_agg / nu,
        n_p,
        hamaker: st.record.hamaker,
        wall_seconds: st.record.wall[3],
        particle_diameter: p.diameter,
        particle_density: p.density,
        aggregate_diameter: d_agg,
        fluid_density: case.flow.rho,
        kinematic_viscosity: nu,
        restitution: p.restitution,
        solid_fraction: n_p as f64 * (p.diameter / d_agg).powi(3),
        granular_temperature,
        n_c0: o.n_c0,
        conclusive: o.conclusive,
        clump_measure: match st.record.measure {
            MeasureUsed::Alpha => "alpha".into(),
            MeasureUsed::Cluster => "cluster".into(),
        },
        two_way: case.coupling.two_way,
        end_time: s.last().map_or(0.0, |x| x.t),
        fluid_steps: st.record.steps,
        particle_substeps: st.record.substeps,
        wall_fluid: st.record.wall[0],
        wall_coupling: st.record.wall[1],
        wall_particles: st.record.wall[2],
    }
}
