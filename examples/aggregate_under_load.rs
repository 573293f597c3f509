//! The packed aggregate of a coupled run under a frozen load, with the DEM alone: which part of
//! the fluid's load makes the packing yield (VALIDATION.md, "Ad = 3: which load makes the
//! packing yield").
//!
//! The positions are those of the run's release frame (its first `particles_*.vtu`), at rest;
//! the load is the `fluid_force` of a later frame of the same run, less its mean and less the
//! force field of a rigid rotation with its torque (so the load only deforms the aggregate),
//! applied as a constant external force. `--region surface` keeps the load of the particles at
//! r >= `--split` R from the centre (R the 99th percentile of r at release) and `core` the rest
//! (each then made force- and torque-free again); `--scale` multiplies it. The cohesion, stiffness
//! and restitution are the run's (result.json); the friction is `--friction`. Every
//! `--report-tau-f` it prints the median non-affine displacement (after the best rigid motion,
//! Kabsch) of the core (r < 6 d_p) and the surface (r > 10 d_p) in d_p, and how many of the
//! release contacts (gap < 1e-3 d_p) have opened beyond 0.05 d_p:
//!
//! ```text
//! cargo run --release --example aggregate_under_load -- RUN_DIR --frame 1 --region surface
//! ```

use clap::Parser;
use gtab::dns::dem::morphology::clusters_bonds;
use gtab::dns::dem::neighbour::Domain;
use gtab::dns::dem::{Cohesion, DemParams, DemSolver, ExternalForce, ParticleSet};
use nalgebra::{Matrix3, Vector3};
use std::path::{Path, PathBuf};

#[derive(Parser)]
struct Args {
    /// A coupled run's output folder with VTK frames (`output.vtk_every_tau_f`) and result.json.
    run: PathBuf,
    /// The frame whose `fluid_force` is the load (0 = the release frame).
    #[arg(long, default_value_t = 1)]
    frame: usize,
    /// Which particles keep their load: all, surface (r >= split R) or core (r < split R).
    #[arg(long, default_value = "all")]
    region: String,
    /// The radius fraction that separates core from surface.
    #[arg(long, default_value_t = 0.8)]
    split: f64,
    /// Factor on the load.
    #[arg(long, default_value_t = 1.0)]
    scale: f64,
    /// Coulomb friction coefficient mu_f of (2.11) (the paper's 0.1).
    #[arg(long, default_value_t = 0.1)]
    friction: f64,
    /// Slip speed below which the friction is scaled linearly to zero (m/s; the DEM's default
    /// 1e-6): smaller holds a sticking contact more nearly static.
    #[arg(long, default_value_t = DemParams::default().slip_regularization)]
    slip_regularization: f64,
    /// Particle sub-steps per collision time tau_col (the DEM's default 20): more resolves the
    /// range of the attraction in finer steps.
    #[arg(long, default_value_t = DemParams::default().collision_steps)]
    collision_steps: f64,
    /// Duration in units of the run's tau_f.
    #[arg(long, default_value_t = 20.0)]
    duration_tau_f: f64,
    /// Report interval in units of tau_f.
    #[arg(long, default_value_t = 5.0)]
    report_tau_f: f64,
}

/// A frame's positions (m) and fluid forces (N), one triple per particle.
type Frame = (Vec<[f64; 3]>, Vec<[f64; 3]>);

/// The point arrays of a particles frame written by `gtab simulate` (VTK XML, raw appended
/// data with UInt64 headers): positions and `fluid_force`.
fn read_frame(path: &Path) -> Result<Frame, String> {
    let bad = |what: &str| format!("{}: {what}", path.display());
    let bytes = std::fs::read(path).map_err(|e| bad(&e.to_string()))?;
    let mark = b"<AppendedData encoding=\"raw\">";
    let at = bytes
        .windows(mark.len())
        .position(|w| w == mark)
        .ok_or_else(|| bad("no raw appended data (not a frame of gtab simulate)"))?;
    let head = String::from_utf8_lossy(&bytes[..at]).to_string();
    let data = at + bytes[at..].iter().position(|&b| b == b'_').unwrap_or(0) + 1;
    let array = |name: &str| -> Result<Vec<[f64; 3]>, String> {
        let key = format!("Name=\"{name}\" NumberOfComponents=\"3\" format=\"appended\" offset=\"");
        let start = head.find(&key).ok_or_else(|| {
            bad(&format!(
                "no point array {name} (frames before fluid_force?)"
            ))
        })? + key.len();
        let off: usize = head[start..]
            .split('"')
            .next()
            .and_then(|o| o.parse().ok())
            .ok_or_else(|| bad("bad offset"))?;
        let at = data + off;
        let len = bytes
            .get(at..at + 8)
            .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")) as usize)
            .ok_or_else(|| bad("truncated"))?;
        let raw = bytes
            .get(at + 8..at + 8 + len)
            .ok_or_else(|| bad("truncated"))?;
        let v: Vec<f64> = raw
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        Ok(v.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect())
    };
    Ok((array("Points")?, array("fluid_force")?))
}

fn v3(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

fn centroid(x: &[[f64; 3]]) -> Vector3<f64> {
    x.iter().map(|&p| v3(p)).sum::<Vector3<f64>>() / x.len() as f64
}

/// `f` less its mean and less the rigid rotation's force field with its torque about the
/// centroid of `x` (equal masses).
fn deforming_part(x: &[[f64; 3]], f: &mut [[f64; 3]]) {
    let c = centroid(x);
    let mean = f.iter().map(|&g| v3(g)).sum::<Vector3<f64>>() / f.len() as f64;
    let mut inertia = Matrix3::zeros();
    let mut torque = Vector3::zeros();
    for (p, g) in x.iter().zip(f.iter()) {
        let r = v3(*p) - c;
        inertia += Matrix3::identity() * r.norm_squared() - r * r.transpose();
        torque += r.cross(&(v3(*g) - mean));
    }
    let spin = inertia.lu().solve(&torque).expect("inertia");
    for (p, g) in x.iter().zip(f.iter_mut()) {
        let h = v3(*g) - mean - spin.cross(&(v3(*p) - c));
        *g = [h.x, h.y, h.z];
    }
}

/// Displacement of each particle from `x0` after the best rigid motion (Kabsch), over `d`.
fn non_affine(x0: &[[f64; 3]], x: &[[f64; 3]], d: f64) -> Vec<f64> {
    let (c0, c1) = (centroid(x0), centroid(x));
    let h: Matrix3<f64> = x0
        .iter()
        .zip(x)
        .map(|(a, b)| (v3(*a) - c0) * (v3(*b) - c1).transpose())
        .sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let s = (vt.transpose() * u.transpose()).determinant().signum();
    let rot = vt.transpose() * Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, s)) * u.transpose();
    x0.iter()
        .zip(x)
        .map(|(a, b)| (v3(*b) - c1 - rot * (v3(*a) - c0)).norm() / d)
        .collect()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

struct FrozenLoad(Vec<[f64; 3]>);

impl ExternalForce for FrozenLoad {
    fn forces(&self, _particles: &ParticleSet, out: &mut [[f64; 3]]) {
        out.copy_from_slice(&self.0);
    }
}

fn main() {
    if let Err(e) = run(Args::parse()) {
        eprintln!("error: {e}");
        std::process::exit(2);
    }
}

fn run(args: Args) -> Result<(), String> {
    if !["all", "surface", "core"].contains(&args.region.as_str()) {
        return Err(format!(
            "--region {}: expected all, surface or core",
            args.region
        ));
    }
    let mut frames: Vec<PathBuf> = std::fs::read_dir(&args.run)
        .map_err(|e| format!("{}: {e}", args.run.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            let name = p.file_name().unwrap().to_string_lossy().to_string();
            name.starts_with("particles_") && name.ends_with(".vtu")
        })
        .collect();
    frames.sort();
    let frame = frames.get(args.frame).ok_or_else(|| {
        format!(
            "{}: --frame {}, but the run has {} particle frames",
            args.run.display(),
            args.frame,
            frames.len()
        )
    })?;
    let (x0, _) = read_frame(&frames[0])?;
    let (_, mut load) = read_frame(frame)?;
    let rpath = args.run.join("result.json");
    let result: serde_json::Value = std::fs::read_to_string(&rpath)
        .map_err(|e| format!("{}: {e} (is the run finished?)", rpath.display()))
        .and_then(|t| serde_json::from_str(&t).map_err(|e| format!("{}: {e}", rpath.display())))?;
    let num = |k: &str| {
        result[k]
            .as_f64()
            .ok_or_else(|| format!("{}: no number {k}", rpath.display()))
    };
    let (d, rho_p, tau_f) = (
        num("particle_diameter")?,
        num("particle_density")?,
        num("tau_f")?,
    );
    let cohesion: Cohesion = serde_json::from_value(result["cohesion"].clone())
        .map_err(|e| format!("{}: cohesion: {e}", rpath.display()))?;
    let params = DemParams {
        cohesion,
        hamaker: num("hamaker")?,
        restitution: num("restitution")?,
        stiffness: result["stiffness"].as_f64(),
        friction: args.friction,
        slip_regularization: args.slip_regularization,
        collision_steps: args.collision_steps,
        skin_over_dp: 0.3,
        ..DemParams::default()
    };
    let c = centroid(&x0);
    let r: Vec<f64> = x0.iter().map(|p| (v3(*p) - c).norm()).collect();
    let big_r = {
        let mut s = r.clone();
        s.sort_by(f64::total_cmp);
        s[(0.99 * (s.len() - 1) as f64) as usize]
    };
    deforming_part(&x0, &mut load);
    for (g, &ri) in load.iter_mut().zip(&r) {
        let keep = match args.region.as_str() {
            "surface" => ri >= args.split * big_r,
            "core" => ri < args.split * big_r,
            _ => true,
        };
        *g = if keep {
            g.map(|v| v * args.scale)
        } else {
            [0.0; 3]
        };
    }
    deforming_part(&x0, &mut load);
    let mean_load = load.iter().map(|g| v3(*g).norm()).sum::<f64>() / load.len() as f64;
    if x0.len() != load.len() {
        return Err(format!(
            "{}: {} forces for {} particles",
            frame.display(),
            load.len(),
            x0.len()
        ));
    }
    let mut set = ParticleSet::equal_spheres(x0.clone(), d, rho_p).map_err(|e| e.to_string())?;
    // the release contacts (surface gap below 1e-3 d_p), by the solver's own cell-list search
    let contacts = clusters_bonds(&set, 1e-3, Domain::Open);
    let mut solver = DemSolver::new(params, &set, None).map_err(|e| e.to_string())?;
    let ext = FrozenLoad(load);
    println!(
        "# {} frame {} region {} x{}: mean |load| {:.3e} N on {} particles, {} release contacts",
        args.run.display(),
        args.frame,
        args.region,
        args.scale,
        mean_load,
        x0.len(),
        contacts.len()
    );
    println!("# t/tau_f  non-affine core (d_p)  surface (d_p)  contacts opened > 0.05 d_p");
    let steps = (args.duration_tau_f / args.report_tau_f).round() as usize;
    for k in 1..=steps {
        solver
            .advance(&mut set, args.report_tau_f * tau_f, &ext)
            .map_err(|e| e.to_string())?;
        let na = non_affine(&x0, &set.pos, d);
        let core = median(
            na.iter()
                .zip(&r)
                .filter(|(_, ri)| **ri < 6.0 * d)
                .map(|(a, _)| *a)
                .collect(),
        );
        let surf = median(
            na.iter()
                .zip(&r)
                .filter(|(_, ri)| **ri > 10.0 * d)
                .map(|(a, _)| *a)
                .collect(),
        );
        let opened = contacts
            .iter()
            .filter(|b| {
                let (i, j) = (b[0] as usize, b[1] as usize);
                (v3(set.pos[i]) - v3(set.pos[j])).norm() - d > 0.05 * d
            })
            .count();
        println!(
            "{:8.1} {:12.4} {:14.4} {:10}",
            k as f64 * args.report_tau_f,
            core,
            surf,
            opened
        );
    }
    Ok(())
}
