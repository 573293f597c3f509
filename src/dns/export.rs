//! Export of the solver's own binary files (the fluid field of `gtab turbulence`, magic
//! `GTABFLUI`, and the coupled run's checkpoint, magic `GTABCPL\0`) to formats other tools read:
//!
//! * VTK ImageData (`.vti`, [`crate::dns::run::vtk`]): the periodic box of `n`^3 cells as
//!   cell data `u` (m/s, the face velocities averaged to the cell centres), `p` (Pa), `alpha`
//!   and `vorticity_magnitude` (1/s); a checkpoint's particles go to a `.vtu` beside it;
//! * HDF5 (`.h5`, feature `hdf5`): named datasets with a `units` attribute each, indexed
//!   `[i, j, k]` = (x, y, z) with cell (i, j, k) centred at ((i + 1/2) dx, (j + 1/2) dx,
//!   (k + 1/2) dx): `velocity` (n, n, n, 3) at the cell centres, `pressure`, `alpha`,
//!   `vorticity_magnitude`, the staggered face velocities `staggered/u|v|w` (u at (i dx,
//!   (j + 1/2) dx, (k + 1/2) dx), ...), and for a checkpoint `particles/position|velocity|
//!   angular_velocity|diameter|mass`; the file's attributes carry the grid, the fluid
//!   properties and the flow statistics (see [`Snapshot::attributes`]).
//!
//! The restart formats stay as they are: this module only reads them through
//! [`FluidState::load`] and [`CoupledState::load_checkpoint`].

use crate::dns::dem::ParticleSet;
use crate::dns::fluid::{FlowStats, FluidParams, FluidSolver, FluidState};
use crate::dns::run::CoupledState;
use crate::dns::run::output::{face_to_cell_centres, vorticity_magnitude};
use crate::dns::run::vtk::{self, Array};
use std::path::{Path, PathBuf};

/// An export failed: the file and what went wrong.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {msg}")]
pub struct ExportError {
    /// The file read or written.
    pub path: String,
    /// What went wrong.
    pub msg: String,
}

fn err(path: &Path, msg: impl std::fmt::Display) -> ExportError {
    ExportError {
        path: path.display().to_string(),
        msg: msg.to_string(),
    }
}

/// Which kind of file a snapshot came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SourceKind {
    /// A fluid field (`gtab turbulence --out`, or one `checkpoint_fluid_*.bin`).
    FluidField,
    /// A coupled run's checkpoint (`checkpoint.bin` and the fluid file it names).
    CoupledCheckpoint,
}

impl SourceKind {
    /// The name written into the exported files.
    pub fn name(self) -> &'static str {
        match self {
            SourceKind::FluidField => "gtab fluid field",
            SourceKind::CoupledCheckpoint => "gtab coupled checkpoint",
        }
    }
}

/// The fluid properties of an export, which the field files do not store.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FluidProperties {
    /// Kinematic viscosity nu, m^2/s.
    pub nu: f64,
    /// Fluid density rho, kg/m^3.
    pub rho: f64,
}

impl Default for FluidProperties {
    /// Air of the paper's table 1, the solver's defaults ([`FluidParams`]).
    fn default() -> Self {
        let p = FluidParams::default();
        FluidProperties {
            nu: p.nu,
            rho: p.rho,
        }
    }
}

/// One instant read from a solver file, ready to export.
#[derive(Debug, Clone)]
pub struct Snapshot {
    /// The file it came from.
    pub source: PathBuf,
    /// Its kind.
    pub kind: SourceKind,
    /// The gas phase.
    pub fluid: FluidState,
    /// The particles of a checkpoint.
    pub particles: Option<ParticleSet>,
    /// The fluid properties used for the statistics.
    pub props: FluidProperties,
    /// Statistics of this field with `props.nu` ([`FluidSolver::statistics`]).
    pub stats: FlowStats,
    /// The Kolmogorov time at release of a checkpoint's run, tau_f0 (s); None for a field file.
    pub tau_f0: Option<f64>,
}

/// Magic of the coupled checkpoint record (see [`crate::dns::run::checkpoint`]).
const COUPLED_MAGIC: &[u8; 8] = b"GTABCPL\0";

/// Reads `path`: a fluid field file, a coupled checkpoint record `checkpoint.bin`, or a coupled
/// run's folder (its `checkpoint.bin`), telling them apart by their magic.
pub fn read(path: &Path, props: FluidProperties) -> Result<Snapshot, ExportError> {
    if !(props.nu.is_finite() && props.nu > 0.0) {
        return Err(err(
            path,
            format!(
                "kinematic viscosity {} m^2/s: needs a finite value > 0",
                props.nu
            ),
        ));
    }
    if !(props.rho.is_finite() && props.rho > 0.0) {
        return Err(err(
            path,
            format!("density {} kg/m^3: needs a finite value > 0", props.rho),
        ));
    }
    let (dir, coupled) = if path.is_dir() {
        (Some(path.to_path_buf()), true)
    } else {
        let mut head = [0u8; 8];
        let mut f = std::fs::File::open(path).map_err(|e| err(path, e))?;
        let got = std::io::Read::read(&mut f, &mut head).map_err(|e| err(path, e))?;
        let coupled = got == 8 && &head == COUPLED_MAGIC;
        let dir = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .map(Path::to_path_buf);
        (dir, coupled)
    };
    let (fluid, particles, tau_f0, kind) = if coupled {
        let dir = dir.unwrap_or_else(|| PathBuf::from("."));
        let st = CoupledState::load_checkpoint(&dir).map_err(|e| err(path, e))?;
        (
            st.fluid,
            Some(st.particles),
            Some(st.record.tau_f0),
            SourceKind::CoupledCheckpoint,
        )
    } else {
        let fluid = FluidState::load(path).map_err(|e| err(path, e))?;
        (fluid, None, None, SourceKind::FluidField)
    };
    let params = FluidParams {
        nu: props.nu,
        rho: props.rho,
        ..FluidParams::default()
    };
    let solver = FluidSolver::new(&fluid.grid, &params).map_err(|e| err(path, e))?;
    let stats = solver.statistics(&fluid);
    Ok(Snapshot {
        source: path.to_path_buf(),
        kind,
        fluid,
        particles,
        props,
        stats,
        tau_f0,
    })
}

/// A value of a file-level attribute.
#[derive(Debug, Clone, PartialEq)]
pub enum AttrValue {
    /// A number.
    F64(f64),
    /// A count.
    U64(u64),
    /// Text.
    Text(String),
}

impl Snapshot {
    /// The cell-centred velocity, (u, v, w) per cell, cell index i + n (j + n k).
    pub fn cell_velocity(&self) -> Vec<f64> {
        let f = &self.fluid;
        face_to_cell_centres(f.grid.n, [&f.u, &f.v, &f.w])
    }

    /// |omega| at the cell centres (1/s), as the VTK frames of a run compute it.
    pub fn vorticity(&self) -> Vec<f64> {
        let f = &self.fluid;
        vorticity_magnitude(f.grid.n, f.grid.dx(), [&f.u, &f.v, &f.w])
    }

    /// The file-level attributes: (name, value, units); units "" for dimensionless and text.
    pub fn attributes(&self) -> Vec<(&'static str, AttrValue, &'static str)> {
        use AttrValue::{F64, Text, U64};
        let g = &self.fluid.grid;
        let s = &self.stats;
        let mut a = vec![
            ("source", Text(self.kind.name().to_string()), ""),
            ("source_file", Text(self.source.display().to_string()), ""),
            (
                "layout",
                Text("cell (i, j, k) centred at ((i+1/2) dx, (j+1/2) dx, (k+1/2) dx), arrays indexed [i, j, k]; periodic box".into()),
                "",
            ),
            ("units", Text("SI".into()), ""),
            ("grid_cells_per_side", U64(g.n as u64), ""),
            ("box_length", F64(g.l), "m"),
            ("grid_spacing", F64(g.dx()), "m"),
            ("time", F64(self.fluid.time), "s"),
            ("step", U64(self.fluid.step), ""),
            ("kinematic_viscosity", F64(self.props.nu), "m^2/s"),
            ("density", F64(self.props.rho), "kg/m^3"),
            ("turbulent_kinetic_energy", F64(s.tke), "m^2/s^2"),
            ("u_rms", F64(s.u_rms), "m/s"),
            ("epsilon", F64(s.epsilon), "m^2/s^3"),
            ("kolmogorov_length", F64(s.eta), "m"),
            ("kolmogorov_time", F64(s.tau_f), "s"),
            ("taylor_microscale", F64(s.lambda), "m"),
            ("re_lambda", F64(s.re_lambda), ""),
            ("k_max_eta", F64(s.k_max_eta), ""),
            ("integral_length", F64(s.integral_length), "m"),
        ];
        if let Some(t) = self.tau_f0 {
            a.push(("tau_f0", F64(t), "s"));
        }
        if let Some(p) = &self.particles {
            a.push(("particles", U64(p.len() as u64), ""));
        }
        a
    }

    /// The fluid fields as the bytes of a VTK ImageData file.
    pub fn vti_bytes(&self) -> std::io::Result<Vec<u8>> {
        let f = &self.fluid;
        let u = self.cell_velocity();
        let vort = self.vorticity();
        vtk::image_data(
            f.grid.n,
            f.grid.dx(),
            f.time,
            &[
                Array::vector("u", &u),
                Array::scalar("p", &f.p),
                Array::scalar("alpha", &f.alpha),
                Array::scalar("vorticity_magnitude", &vort),
            ],
        )
    }

    /// A checkpoint's particles as the bytes of a VTK UnstructuredGrid of vertices (point data
    /// `velocity`, `omega`, `diameter`); None for a field file.
    pub fn particles_vtu_bytes(&self) -> Option<std::io::Result<Vec<u8>>> {
        let p = self.particles.as_ref()?;
        let v: Vec<f64> = p.vel.iter().flatten().copied().collect();
        let w: Vec<f64> = p.omega.iter().flatten().copied().collect();
        Some(vtk::vertices(
            &p.pos,
            self.fluid.time,
            &[
                Array::vector("velocity", &v),
                Array::vector("omega", &w),
                Array::scalar("diameter", &p.diameter),
            ],
        ))
    }
}

/// `v` (one value per cell, x fastest: i + n (j + n k)) reordered to `[i][j][k]` (C order with
/// k fastest), the order in which h5py and numpy index `a[i, j, k]`; `c` components per cell.
pub fn to_ijk(n: usize, v: &[f64], c: usize) -> Vec<f64> {
    let mut out = vec![0.0; v.len()];
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let src = i + n * (j + n * k);
                let dst = k + n * (j + n * i);
                out[dst * c..dst * c + c].copy_from_slice(&v[src * c..src * c + c]);
            }
        }
    }
    out
}

/// Writes the snapshot as an HDF5 file (see the module docs for its layout).
#[cfg(feature = "hdf5")]
pub fn write_h5(path: &Path, s: &Snapshot) -> Result<(), ExportError> {
    h5::write(path, s).map_err(|e| err(path, e))
}

#[cfg(feature = "hdf5")]
mod h5 {
    use super::{AttrValue, Snapshot, to_ijk};
    use hdf5::types::VarLenUnicode;
    use std::path::Path;

    fn text(s: &str) -> hdf5::Result<VarLenUnicode> {
        s.parse::<VarLenUnicode>()
            .map_err(|e| hdf5::Error::from(e.to_string().as_str()))
    }

    fn attr_text(loc: &hdf5::Location, name: &str, value: &str) -> hdf5::Result<()> {
        loc.new_attr::<VarLenUnicode>()
            .create(name)?
            .write_scalar(&text(value)?)
    }

    fn dataset(
        g: &hdf5::Group,
        name: &str,
        shape: &[usize],
        v: &[f64],
        units: &str,
        description: &str,
    ) -> hdf5::Result<()> {
        let ds = g.new_dataset::<f64>().shape(shape).create(name)?;
        ds.write_raw(v)?;
        attr_text(&ds, "units", units)?;
        attr_text(&ds, "description", description)
    }

    pub(super) fn write(path: &Path, s: &Snapshot) -> hdf5::Result<()> {
        let f = hdf5::File::create(path)?;
        for (name, value, units) in s.attributes() {
            match value {
                AttrValue::F64(x) => f.new_attr::<f64>().create(name)?.write_scalar(&x)?,
                AttrValue::U64(x) => f.new_attr::<u64>().create(name)?.write_scalar(&x)?,
                AttrValue::Text(t) => attr_text(&f, name, &t)?,
            }
            if !units.is_empty() {
                attr_text(&f, &format!("{name}_units"), units)?;
            }
        }
        let n = s.fluid.grid.n;
        let fl = &s.fluid;
        let cube = [n, n, n];
        dataset(
            &f,
            "velocity",
            &[n, n, n, 3],
            &to_ijk(n, &s.cell_velocity(), 3),
            "m/s",
            "fluid velocity (u, v, w) at the cell centres: the two neighbouring face values averaged",
        )?;
        dataset(
            &f,
            "pressure",
            &cube,
            &to_ijk(n, &fl.p, 1),
            "Pa",
            "pressure at the cell centres, from the last projection",
        )?;
        dataset(
            &f,
            "alpha",
            &cube,
            &to_ijk(n, &fl.alpha, 1),
            "1",
            "fluid volume fraction at the cell centres",
        )?;
        dataset(
            &f,
            "vorticity_magnitude",
            &cube,
            &to_ijk(n, &s.vorticity(), 1),
            "1/s",
            "|curl u| at the cell centres",
        )?;
        let st = f.create_group("staggered")?;
        attr_text(
            &st,
            "description",
            "the solver's face velocities: u at (i dx, (j+1/2) dx, (k+1/2) dx), v at ((i+1/2) dx, j dx, (k+1/2) dx), w at ((i+1/2) dx, (j+1/2) dx, k dx)",
        )?;
        for (name, v) in [("u", &fl.u), ("v", &fl.v), ("w", &fl.w)] {
            dataset(
                &st,
                name,
                &cube,
                &to_ijk(n, v, 1),
                "m/s",
                "velocity component on its faces",
            )?;
        }
        if let Some(p) = &s.particles {
            let g = f.create_group("particles")?;
            let np = p.len();
            let flat = |v: &[[f64; 3]]| v.iter().flatten().copied().collect::<Vec<f64>>();
            dataset(
                &g,
                "position",
                &[np, 3],
                &flat(&p.pos),
                "m",
                "particle centres",
            )?;
            dataset(
                &g,
                "velocity",
                &[np, 3],
                &flat(&p.vel),
                "m/s",
                "particle velocities",
            )?;
            dataset(
                &g,
                "angular_velocity",
                &[np, 3],
                &flat(&p.omega),
                "rad/s",
                "particle angular velocities",
            )?;
            dataset(
                &g,
                "diameter",
                &[np],
                &p.diameter,
                "m",
                "particle diameters",
            )?;
            dataset(&g, "mass", &[np], &p.mass, "kg", "particle masses")?;
        }
        f.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_ijk_puts_x_first() {
        let n = 2;
        // v = i + 10 j + 100 k at index i + n (j + n k).
        let mut v = vec![0.0; 8];
        for k in 0..n {
            for j in 0..n {
                for i in 0..n {
                    v[i + n * (j + n * k)] = (i + 10 * j + 100 * k) as f64;
                }
            }
        }
        let o = to_ijk(n, &v, 1);
        for i in 0..n {
            for j in 0..n {
                for k in 0..n {
                    assert_eq!(o[k + n * (j + n * i)], (i + 10 * j + 100 * k) as f64);
                }
            }
        }
    }
}
