//! The fluid state owned by the caller, and its checkpoint file.

use super::{FluidError, Grid};
use std::path::Path;

/// State of the forcing controller carried from step to step (part of the checkpoint so a
/// restart continues bit for bit).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ForcingState {
    /// Forcing coefficient Q_t of (2.3) that the controller chose from the budget of the last
    /// step, applied in the next one (1/s; see [`super::forcing`]).
    pub q_t: f64,
    /// Running mean of the dissipation rate (m^2/s^3); 0 = none measured yet.
    pub epsilon_filtered: f64,
    /// Kinetic-energy target of the last step (m^2/s^2).
    pub k_target: f64,
}

/// Everything that defines the gas phase at one instant. The caller owns it; the
/// [`super::FluidSolver`] only borrows it.
#[derive(Debug, Clone, PartialEq)]
pub struct FluidState {
    /// The grid.
    pub grid: Grid,
    /// Fluid velocity u (not alpha u) on the x-faces (m/s).
    pub u: Vec<f64>,
    /// Fluid velocity v on the y-faces (m/s).
    pub v: Vec<f64>,
    /// Fluid velocity w on the z-faces (m/s).
    pub w: Vec<f64>,
    /// Pressure p at cell centres (Pa), from the last projection.
    pub p: Vec<f64>,
    /// Fluid volume fraction alpha at cell centres at `time` (1 = single phase).
    pub alpha: Vec<f64>,
    /// Time (s).
    pub time: f64,
    /// Steps taken.
    pub step: u64,
    /// Right-hand side of the alpha u equation at the previous step (Adams-Bashforth 2), on
    /// the u/v/w faces (m/s^2).
    pub rhs_prev: [Vec<f64>; 3],
    /// Time step of the previous step (s); 0 before the first step (which is then Euler).
    pub dt_prev: f64,
    /// Forcing controller state.
    pub forcing: ForcingState,
}

const MAGIC: &[u8; 8] = b"GTABFLUI";
/// Version of the checkpoint layout written by [`FluidState::save`].
pub const CHECKPOINT_VERSION: u32 = 1;

impl FluidState {
    /// Fluid at rest, alpha = 1, p = 0, at t = 0.
    pub fn at_rest(grid: Grid) -> Self {
        let c = grid.cells();
        FluidState {
            grid,
            u: vec![0.0; c],
            v: vec![0.0; c],
            w: vec![0.0; c],
            p: vec![0.0; c],
            alpha: vec![1.0; c],
            time: 0.0,
            step: 0,
            rhs_prev: [vec![0.0; c], vec![0.0; c], vec![0.0; c]],
            dt_prev: 0.0,
            forcing: ForcingState::default(),
        }
    }

    /// Velocity component `d` (0 = u, 1 = v, 2 = w).
    pub fn velocity(&self, d: usize) -> &[f64] {
        match d {
            0 => &self.u,
            1 => &self.v,
            _ => &self.w,
        }
    }

    /// Velocity component `d` (0 = u, 1 = v, 2 = w), mutable.
    pub fn velocity_mut(&mut self, d: usize) -> &mut Vec<f64> {
        match d {
            0 => &mut self.u,
            1 => &mut self.v,
            _ => &mut self.w,
        }
    }

    /// Checks that every array has `grid.cells()` values and that alpha is in (0, 1].
    pub fn validate(&self) -> Result<(), FluidError> {
        let c = self.grid.cells();
        let arrays: [(&str, &Vec<f64>); 8] = [
            ("u", &self.u),
            ("v", &self.v),
            ("w", &self.w),
            ("p", &self.p),
            ("alpha", &self.alpha),
            ("rhs_prev[0]", &self.rhs_prev[0]),
            ("rhs_prev[1]", &self.rhs_prev[1]),
            ("rhs_prev[2]", &self.rhs_prev[2]),
        ];
        for (name, a) in arrays {
            if a.len() != c {
                return Err(FluidError::Shape(format!(
                    "field {name} has {} values, the {}^3 grid needs {c}",
                    a.len(),
                    self.grid.n
                )));
            }
        }
        if let Some((s, &a)) = self
            .alpha
            .iter()
            .enumerate()
            .find(|(_, a)| !(**a > 0.0 && **a <= 1.0))
        {
            return Err(FluidError::invalid_at("alpha", s, a, "(0, 1]"));
        }
        Ok(())
    }

    /// Writes the whole state to `path` atomically (temporary file, fsync, rename): a versioned
    /// little-endian binary file (magic `GTABFLUI`, version, grid, scalars, then the arrays).
    pub fn save(&self, path: &Path) -> Result<(), FluidError> {
        let b = self.checkpoint_bytes();
        crate::util::atomic::write_atomic(path, &b).map_err(|e| FluidError::Checkpoint {
            path: path.display().to_string(),
            msg: e.to_string(),
        })
    }

    /// The bytes [`FluidState::save`] writes.
    pub fn checkpoint_bytes(&self) -> Vec<u8> {
        let c = self.grid.cells();
        let mut b = Vec::with_capacity(128 + 8 * 8 * c);
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&CHECKPOINT_VERSION.to_le_bytes());
        b.extend_from_slice(&(self.grid.n as u64).to_le_bytes());
        for x in [
            self.grid.l,
            self.time,
            self.dt_prev,
            self.forcing.q_t,
            self.forcing.epsilon_filtered,
            self.forcing.k_target,
        ] {
            b.extend_from_slice(&x.to_le_bytes());
        }
        b.extend_from_slice(&self.step.to_le_bytes());
        for a in [
            &self.u,
            &self.v,
            &self.w,
            &self.p,
            &self.alpha,
            &self.rhs_prev[0],
            &self.rhs_prev[1],
            &self.rhs_prev[2],
        ] {
            for x in a {
                b.extend_from_slice(&x.to_le_bytes());
            }
        }
        b
    }

    /// Reads a checkpoint written by [`FluidState::save`], checking magic, version and size.
    pub fn load(path: &Path) -> Result<Self, FluidError> {
        let err = |msg: String| FluidError::Checkpoint {
            path: path.display().to_string(),
            msg,
        };
        let b = std::fs::read(path).map_err(|e| err(e.to_string()))?;
        if b.len() < 12 || &b[..8] != MAGIC {
            return Err(err("not a gtab fluid checkpoint (bad magic)".into()));
        }
        let version = u32::from_le_bytes(b[8..12].try_into().unwrap());
        if version != CHECKPOINT_VERSION {
            return Err(err(format!(
                "checkpoint version {version}, this build reads version {CHECKPOINT_VERSION}"
            )));
        }
        let mut pos = 12;
        let u64_at = |pos: &mut usize| -> Result<u64, FluidError> {
            let s = b
                .get(*pos..*pos + 8)
                .ok_or_else(|| err(format!("truncated at byte {pos}")))?;
            *pos += 8;
            Ok(u64::from_le_bytes(s.try_into().unwrap()))
        };
        let n = u64_at(&mut pos)? as usize;
        if !(Grid::MIN_N..=Grid::MAX_N).contains(&n) {
            return Err(err(format!("grid n = {n} outside [4, 1024]")));
        }
        let mut f = [0.0; 6];
        for x in f.iter_mut() {
            *x = f64::from_bits(u64_at(&mut pos)?);
        }
        let step = u64_at(&mut pos)?;
        let c = n * n * n;
        let expected = pos + 8 * 8 * c;
        if b.len() != expected {
            return Err(err(format!(
                "size {} bytes, a {n}^3 checkpoint has {expected}",
                b.len()
            )));
        }
        let grid = Grid::new(n, f[0]).map_err(|e| err(e.to_string()))?;
        let mut arrays = (0..8).map(|a| {
            let start = pos + 8 * c * a;
            b[start..start + 8 * c]
                .chunks_exact(8)
                .map(|s| f64::from_le_bytes(s.try_into().unwrap()))
                .collect::<Vec<f64>>()
        });
        let mut next = || arrays.next().unwrap();
        let state = FluidState {
            grid,
            u: next(),
            v: next(),
            w: next(),
            p: next(),
            alpha: next(),
            rhs_prev: [next(), next(), next()],
            time: f[1],
            dt_prev: f[2],
            forcing: ForcingState {
                q_t: f[3],
                epsilon_filtered: f[4],
                k_target: f[5],
            },
            step,
        };
        state.validate().map_err(|e| err(e.to_string()))?;
        Ok(state)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn save_load_round_trip_is_exact() {
        let g = Grid::new(5, 0.01).unwrap();
        let mut s = FluidState::at_rest(g);
        for (i, x) in s.u.iter_mut().enumerate() {
            *x = (i as f64).sin() * 1e-3;
        }
        s.alpha[7] = 0.6;
        s.rhs_prev[2][3] = -4.5;
        s.time = 0.125;
        s.step = 42;
        s.dt_prev = 1e-5;
        s.forcing.q_t = 3.25;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.chk");
        s.save(&p).unwrap();
        let r = FluidState::load(&p).unwrap();
        assert_eq!(r, s);
    }

    #[test]
    fn damaged_checkpoints_are_rejected_with_reason() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("t.chk");
        FluidState::at_rest(Grid::new(4, 1.0).unwrap())
            .save(&p)
            .unwrap();
        let mut b = std::fs::read(&p).unwrap();
        b.truncate(b.len() - 8);
        std::fs::write(&p, &b).unwrap();
        let e = FluidState::load(&p).unwrap_err().to_string();
        assert!(e.contains("t.chk") && e.contains("size"), "{e}");
        std::fs::write(&p, b"hello world, not a checkpoint").unwrap();
        let e = FluidState::load(&p).unwrap_err().to_string();
        assert!(e.contains("magic"), "{e}");
    }
}
