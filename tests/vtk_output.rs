//! The VTK XML output read back by VTK's own Python readers and by meshio
//! (tests/python/vtk_read_back.py): the periodic box as n^3 cells, values equal to the solver's
//! arrays, the particles' data, the run's `.pvd` with the frames' times, and a restarted run's
//! collection equal to an unbroken one's.
//!
//! The Python interpreter is `GTAB_TEST_PYTHON` (set by .ci/run to its virtual environment with
//! numpy, meshio and vtk from PyPI), else `python3`. Where neither has those modules the
//! read-back checks are skipped with a message, unless `GTAB_TEST_PYTHON` is set: then they fail.

mod common;

use common::write_cube;
use gtab::dns::run::case::Case;
use gtab::dns::run::output::{FluidFrame, ParticleFrame, write_fields_vti, write_particles_vtu};
use gtab::dns::run::vtk::Collection;
use gtab::dns::run::{PVD_NAME, RunOptions, run};
use gtab::util::progress::NoProgress;
use std::path::Path;

fn script() -> String {
    common::python_script("vtk_read_back.py")
}

/// The interpreter with numpy, meshio and vtk, or None (skip) where there is none and CI did
/// not name one.
fn python() -> Option<String> {
    common::read_back_python(
        &script(),
        "numpy, meshio and vtk",
        "pip install numpy meshio vtk",
    )
}

fn read_back(py: &str, args: &[&str]) {
    common::run_read_back(py, &script(), args)
}

fn raw(path: &Path, v: &[f64]) {
    let b: Vec<u8> = v.iter().flat_map(|x| x.to_le_bytes()).collect();
    std::fs::write(path, b).unwrap();
}

#[test]
fn written_fields_and_particles_read_back_with_the_solvers_values() {
    let Some(py) = python() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // a field of no symmetry: every value distinct, so a transposed or shifted array shows
    let n = 5;
    let dx = 0.37;
    let c = n * n * n;
    let field = |a: f64, b: f64| -> Vec<f64> {
        (0..c)
            .map(|m| (a * m as f64).sin() + b * (m % 7) as f64)
            .collect()
    };
    let (u, v, w) = (field(0.31, 0.1), field(0.17, -0.2), field(0.53, 0.05));
    let p = field(0.11, 3.0);
    let alpha: Vec<f64> = (0..c).map(|m| 1.0 - 0.001 * m as f64).collect();
    let (fx, fy, fz) = (field(0.7, 1.0), field(0.9, 0.0), field(1.3, -1.0));
    for (name, a) in [
        ("u", &u),
        ("v", &v),
        ("w", &w),
        ("p", &p),
        ("alpha", &alpha),
        ("fx", &fx),
        ("fy", &fy),
        ("fz", &fz),
    ] {
        raw(&d.join(format!("{name}.f64")), a);
    }
    write_fields_vti(
        &d.join("fields.vti"),
        0.125,
        &FluidFrame {
            n,
            dx,
            velocity: [&u, &v, &w],
            pressure: &p,
            alpha: &alpha,
            f_inter: [&fx, &fy, &fz],
        },
    )
    .unwrap();
    let pos = [[0.1, 0.2, 0.3], [1.0, 1.1, 1.2], [0.5, 0.25, 0.125]];
    let vel = [[1.0, -2.0, 3.0], [0.5, 0.0, -0.5], [7.0, 8.0, 9.0]];
    let omega = [[10.0, 20.0, 30.0], [-1.0, -2.0, -3.0], [0.0, 0.0, 1e5]];
    let cluster_id = [0, 1, 0];
    let coordination = [1, 0, 1];
    let in_aggregate = [1u8, 0, 1];
    raw(&d.join("pos.f64"), pos.as_flattened());
    raw(&d.join("vel.f64"), vel.as_flattened());
    raw(&d.join("omega.f64"), omega.as_flattened());
    let force = [[1e-9, -2e-9, 3e-10], [0.0; 3], [-4e-12, 5e-11, 6e-8]];
    raw(&d.join("force.f64"), force.as_flattened());
    let ints: Vec<u8> = cluster_id
        .iter()
        .chain(&coordination)
        .chain(&in_aggregate.map(i32::from))
        .flat_map(|x: &i32| x.to_le_bytes())
        .collect();
    std::fs::write(d.join("ints.i32"), ints).unwrap();
    write_particles_vtu(
        &d.join("particles.vtu"),
        0.125,
        &ParticleFrame {
            pos: &pos,
            vel: &vel,
            omega: &omega,
            diameter: &[1e-5; 3],
            cluster_id: &cluster_id,
            coordination_number: &coordination,
            in_aggregate: &in_aggregate,
            fluid_force: &force,
        },
    )
    .unwrap();
    read_back(
        &py,
        &[
            "values",
            &d.display().to_string(),
            &n.to_string(),
            &format!("{dx:e}"),
        ],
    );
}

/// The 27-particle cube of tests/coupled_runs.rs, strongly cohesive, on 16^3 cells, with a
/// VTK frame every `every` tau_f up to `end` tau_f.
fn tiny_case(dir: &Path, end: f64, every: f64) -> Case {
    let cube = write_cube(dir);
    let text = format!(
        "[flow]\ngrid = 16\nbox_over_dp = 100\n[turbulence]\nre_lambda = 15\nseed = 3\n\
         [particles]\nhamaker = 1e-17\n\
         [aggregate]\ndiameter_over_dp = 3\nfile = \"{}\"\n\
         [protocol]\nhold_eddy_times = 0.05\nend_tau_f = {end}\n\
         [diagnostics]\nclump_measure = \"cluster\"\n\
         [output]\ncheckpoint_every = 10\nvtk_every_tau_f = {every}\n",
        cube.display()
    );
    Case::from_toml(&text, "tiny").unwrap()
}

#[test]
fn a_run_writes_a_pvd_of_the_periodic_box_with_times_and_restarts_keep_it() {
    let dir = tempfile::tempdir().unwrap();
    let case = tiny_case(dir.path(), 3.0, 1.0);
    let a = dir.path().join("a");
    let opts = |out: &Path, restart, max_steps| RunOptions {
        out: out.to_path_buf(),
        restart,
        max_steps,
    };
    let r = run(&case, &opts(&a, false, None), &mut NoProgress)
        .unwrap()
        .unwrap();
    let frames = Collection::load(&a.join(PVD_NAME));
    // frames at t/tau_f = 0, 1, 2, 3 (the last where the run ends at 3), two parts each
    assert!(
        (6..=8).contains(&frames.len()),
        "{} datasets:\n{}",
        frames.len(),
        frames.to_xml()
    );
    for e in std::fs::read_dir(&a).unwrap() {
        let name = e.unwrap().file_name().into_string().unwrap();
        if name.ends_with(".vti") || name.ends_with(".vtu") {
            assert!(frames.to_xml().contains(&name), "{name} not in run.pvd");
        }
    }
    // the pvd times are times since release, as in timeseries.csv
    let ts = std::fs::read_to_string(a.join("timeseries.csv")).unwrap();
    let t: Vec<f64> = ts
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect();
    let xml = frames.to_xml();
    for line in xml.lines().filter(|l| l.contains("<DataSet")) {
        let v: f64 = line.split('"').nth(1).unwrap().parse().unwrap();
        assert!(t.contains(&v), "{v} is no sample time");
    }
    // a run interrupted and restarted lists the same frames
    let b = dir.path().join("b");
    assert!(
        run(
            &case,
            &opts(&b, false, Some(r.fluid_steps / 2)),
            &mut NoProgress
        )
        .unwrap()
        .is_none()
    );
    run(&case, &opts(&b, true, None), &mut NoProgress)
        .unwrap()
        .unwrap();
    assert_eq!(
        std::fs::read_to_string(b.join(PVD_NAME)).unwrap(),
        std::fs::read_to_string(a.join(PVD_NAME)).unwrap()
    );
    let Some(py) = python() else { return };
    // the fluid density of the case (the default 1.2 kg/m^3): the frames' momentum balance
    let rho = case.fluid.density.to_string();
    read_back(&py, &["run", &a.display().to_string(), "16", "27", &rho]);
}

#[test]
fn no_frames_with_vtk_off() {
    let dir = tempfile::tempdir().unwrap();
    let case = tiny_case(dir.path(), 1.0, 0.0);
    let a = dir.path().join("a");
    run(
        &case,
        &RunOptions {
            out: a.clone(),
            ..Default::default()
        },
        &mut NoProgress,
    )
    .unwrap()
    .unwrap();
    assert!(!a.join(PVD_NAME).exists());
    assert!(std::fs::read_dir(&a).unwrap().all(|e| {
        let n = e.unwrap().file_name().into_string().unwrap();
        !n.ends_with(".vti") && !n.ends_with(".vtu")
    }));
}
