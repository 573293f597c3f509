//! Checkpoints of a coupled run, written atomically every `output.checkpoint_every` fluid steps.
//!
//! DIR/checkpoint.bin holds this module's versioned binary (little-endian): the magic
//! `GTABCPL\0`, the format version ([`CHECKPOINT_VERSION`]), the run record, the particles and
//! the samples; the fluid state is in DIR/checkpoint_fluid_{0,1}.bin alternately
//! (`FluidState::save`). checkpoint.bin is written last and names the fluid file it goes with,
//! so a crash at any point leaves a consistent pair.
//!
//! From version 3 each sample also holds the slip by depth, and checkpoint.bin ends with the
//! CRC-32 (IEEE, `crc32fast`) of the fluid file it names and the CRC-32 of its own bytes before
//! it, both checked on load: a damaged byte in either file is an error naming the file, not a
//! silently different run. Versions 1 and 2 (no checksums) are still read.
//!
//! [`read_checkpoint`] is the public reader (fluid fields, particles and record of a folder).

use super::io_err;
use super::output::Sample;
use super::state::{CoupledState, MeasureUsed, Phase, RunRecord};
use crate::dns::coupling::CouplingError;
use crate::dns::dem::ParticleSet;
use crate::dns::fluid::FluidState;
use crate::util::atomic::write_atomic;
use std::path::{Path, PathBuf};

/// Reads the checkpoint pair of the run folder `dir` (checkpoint.bin and the fluid file it
/// names): the fluid fields, the particles and the run record, every checksum checked.
pub fn read_checkpoint(dir: &Path) -> Result<CoupledState, CouplingError> {
    CoupledState::load_checkpoint(dir)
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

/// Writes each file atomically, in order.
pub(super) fn write_files(files: Vec<(PathBuf, Vec<u8>)>) -> Result<(), CouplingError> {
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
pub(super) struct CheckpointWriter {
    pending: Option<std::thread::JoinHandle<Result<(), CouplingError>>>,
}

impl CheckpointWriter {
    /// Waits for the write in flight, if any.
    pub(super) fn wait(&mut self) -> Result<(), CouplingError> {
        match self.pending.take() {
            Some(h) => h.join().unwrap_or_else(|_| {
                Err(CouplingError::Failure("checkpoint writer panicked".into()))
            }),
            None => Ok(()),
        }
    }

    /// Starts writing `files` once the last write is done.
    pub(super) fn submit(&mut self, files: Vec<(PathBuf, Vec<u8>)>) -> Result<(), CouplingError> {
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
