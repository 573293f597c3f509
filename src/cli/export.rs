//! `gtab export`: a fluid field of `gtab turbulence` or a coupled run's checkpoint as a VTK
//! ImageData file or an HDF5 file that other tools read ([`crate::dns::export`]).

use crate::dns::export::{self, FluidProperties, Snapshot};
use crate::dns::run::case::Case;
use crate::util::atomic::write_atomic;
use anyhow::Context;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// The formats of `gtab export --to`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// VTK XML ImageData of the n^3 periodic box as cell data (ParaView, VTK, PyVista, meshio);
    /// a checkpoint's particles go to OUT with `_particles.vtu` in place of `.vti`.
    Vti,
    /// HDF5 with named, unit-annotated datasets (h5py, xarray, h5dump).
    H5,
}

impl Format {
    fn extension(self) -> &'static str {
        match self {
            Format::Vti => "vti",
            Format::H5 => "h5",
        }
    }
}

/// Arguments of `gtab export`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A fluid field (`gtab turbulence --out`, or a run's checkpoint_fluid_*.bin), a coupled
    /// run's checkpoint.bin, or a coupled run's folder.
    pub field: PathBuf,
    /// The output format.
    #[arg(long, value_enum)]
    pub to: Format,
    /// Output file (`-` = stdout); default: FIELD with the format's extension (for a run's
    /// folder, DIR/checkpoint.vti or DIR/checkpoint.h5).
    #[arg(long, alias = "output")]
    pub out: Option<PathBuf>,
    /// Case file whose `[fluid]` density and kinematic viscosity to use (the field files do not store them).
    #[arg(long, conflicts_with_all = ["nu", "density"])]
    pub case: Option<PathBuf>,
    /// Kinematic viscosity nu (m^2/s) for the statistics; default that of the solver, 1.5e-5.
    #[arg(long = "kinematic-viscosity", alias = "nu")]
    pub nu: Option<f64>,
    /// Fluid density rho (kg/m^3); default that of the solver, 1.2.
    #[arg(long)]
    pub density: Option<f64>,
}

fn default_out(field: &Path, to: Format) -> PathBuf {
    if field.is_dir() {
        field.join(format!("checkpoint.{}", to.extension()))
    } else {
        field.with_extension(to.extension())
    }
}

/// Runs `gtab export`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mut props = FluidProperties::default();
    if let Some(c) = &args.case {
        let case = Case::load(c).map_err(anyhow::Error::new)?;
        props.nu = case.fluid.kinematic_viscosity;
        props.rho = case.fluid.density;
    }
    if let Some(nu) = args.nu {
        props.nu = nu;
    }
    if let Some(rho) = args.density {
        props.rho = rho;
    }
    let snap = export::read(&args.field, props)?;
    let out = args
        .out
        .clone()
        .unwrap_or_else(|| default_out(&args.field, args.to));
    let to_stdout = out.as_os_str() == "-";
    match args.to {
        Format::Vti => {
            let bytes = snap
                .vti_bytes()
                .with_context(|| out.display().to_string())?;
            emit(&out, to_stdout, &bytes)?;
            if let Some(p) = snap.particles_vtu_bytes() {
                let bytes = p?;
                if to_stdout {
                    eprintln!(
                        "gtab export: the {} particles are not written with --out - (name a file to get them as a .vtu beside it)",
                        snap.particles.as_ref().map_or(0, |p| p.len())
                    );
                } else {
                    let pp = particles_path(&out);
                    write_atomic(&pp, &bytes).with_context(|| pp.display().to_string())?;
                    report(&snap, &pp);
                }
            }
        }
        Format::H5 => write_h5(&snap, &out, to_stdout)?,
    }
    if !to_stdout {
        report(&snap, &out);
    }
    Ok(())
}

fn particles_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "export".into());
    out.with_file_name(format!("{stem}_particles.vtu"))
}

fn emit(out: &Path, to_stdout: bool, bytes: &[u8]) -> anyhow::Result<()> {
    if to_stdout {
        let mut o = std::io::stdout().lock();
        o.write_all(bytes).context("stdout")?;
        o.flush().context("stdout")?;
        Ok(())
    } else {
        write_atomic(out, bytes).with_context(|| out.display().to_string())
    }
}

fn report(snap: &Snapshot, out: &Path) {
    let g = &snap.fluid.grid;
    eprintln!(
        "{} ({}^3, t = {:.4e} s, Re_lambda {:.2}) -> {}",
        snap.source.display(),
        g.n,
        snap.fluid.time,
        snap.stats.re_lambda,
        out.display()
    );
}

#[cfg(feature = "hdf5")]
fn write_h5(snap: &Snapshot, out: &Path, to_stdout: bool) -> anyhow::Result<()> {
    if to_stdout {
        // The library writes files only: a temporary file, then its bytes.
        let dir = tempfile_dir()?;
        let tmp = dir.join("export.h5");
        let r = export::write_h5(&tmp, snap)
            .map_err(anyhow::Error::new)
            .and_then(|_| std::fs::read(&tmp).context("reading the temporary HDF5 file"));
        let _ = std::fs::remove_dir_all(&dir);
        emit(out, true, &r?)
    } else {
        // Written beside the target and renamed, so a failed export leaves no half file.
        let tmp = out.with_extension("h5.partial");
        let r = export::write_h5(&tmp, snap).map_err(anyhow::Error::new);
        if r.is_err() {
            let _ = std::fs::remove_file(&tmp);
            return r;
        }
        std::fs::rename(&tmp, out).with_context(|| out.display().to_string())
    }
}

#[cfg(feature = "hdf5")]
fn tempfile_dir() -> anyhow::Result<PathBuf> {
    let base = std::env::temp_dir();
    for i in 0..1000u32 {
        let d = base.join(format!("gtab-export-{}-{i}", std::process::id()));
        if std::fs::create_dir(&d).is_ok() {
            return Ok(d);
        }
    }
    anyhow::bail!("no temporary folder could be made in {}", base.display())
}

#[cfg(not(feature = "hdf5"))]
fn write_h5(_: &Snapshot, out: &Path, _: bool) -> anyhow::Result<()> {
    anyhow::bail!(
        "{}: this gtab was built without the `hdf5` feature (cargo build --features hdf5, with the system libhdf5); --to vti works without it",
        out.display()
    )
}
