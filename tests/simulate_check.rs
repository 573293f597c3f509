//! `gtab simulate CASE.toml --check`: the resolved case as TOML or JSON without a run, the
//! error and exit 2 for a bad case; the deprecated `[particles]` spelling; a JKR case runs.

mod common;

use common::write_cube;
use gtab::dns::dem::Cohesion;
use gtab::dns::run::case::{Case, PARTICLES_DEPRECATED};
use gtab::dns::run::{RunOptions, run};
use gtab::util::progress::NoProgress;
use std::path::Path;
use std::process::{Command, Output};

fn check(case: &Path, json: bool) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_gtab"));
    cmd.arg("simulate").arg(case).arg("--check");
    if json {
        cmd.arg("--json");
    }
    cmd.current_dir(case.parent().unwrap()).output().unwrap()
}

fn tiny_text(cube: &Path, particle: &str) -> String {
    format!(
        "[flow]\ngrid = 16\nbox_over_dp = 100\n[turbulence]\nre_lambda = 15\nseed = 3\n\
         {particle}\n\
         [aggregate]\ndiameter_over_dp = 3\nfile = \"{}\"\n\
         [protocol]\nhold_eddy_times = 0.05\nend_tau_f = 3\nstop_fraction = 0.5\n\
         [diagnostics]\nclump_measure = \"cluster\"\n[output]\ncheckpoint_every = 10\n",
        cube.display()
    )
}

#[test]
fn check_prints_the_resolved_case_as_toml_or_json_and_runs_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("case.toml");
    std::fs::write(
        &p,
        "preset = \"re43\"\n[particle]\ncohesion = \"jkr\"\nadhesion_number = 2.0\n",
    )
    .unwrap();
    let out = check(&p, false);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Every default is written, and the text reads back as the same case.
    let back = Case::from_toml(&stdout, "resolved").unwrap();
    assert_eq!(back, Case::load(&p).unwrap().resolved());
    assert_eq!(
        (back.flow.grid, back.turbulence.re_lambda),
        (Some(64), Some(43.0))
    );
    assert_eq!(back.aggregate.n_p, Some(682));
    for key in [
        "youngs_modulus = 70000000000.0",
        "poisson_ratio = 0.25",
        "cohesion = \"jkr\"",
        "[coupling]",
        "interphase_scheme",
    ] {
        assert!(stdout.contains(key), "{key} missing from\n{stdout}");
    }
    // JSON: the same values.
    let out = check(&p, true);
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["particle"]["cohesion"], "jkr");
    assert_eq!(v["particle"]["adhesion_number"], 2.0);
    assert_eq!(v["particle"]["youngs_modulus"], 7e10);
    assert_eq!(v["flow"]["grid"], 64);
    assert_eq!(v["protocol"]["end_tau_f"], 1000.0);
    // Nothing was written: no output folder.
    assert!(!dir.path().join("simulate-out").exists());
}

#[test]
fn check_of_a_bad_case_prints_the_error_and_exits_2() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("bad.toml");
    std::fs::write(&p, "[particle]\nhamaker = 1e-20\nhamakr = 2e-20\n").unwrap();
    let out = check(&p, false);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("hamakr") && err.contains("bad.toml"), "{err}");
    assert!(out.stdout.is_empty());
    std::fs::write(
        &p,
        "[particle]\ncohesion = \"jkr\"\nhamaker = 1e-20\npoisson_ratio = 0.6\n",
    )
    .unwrap();
    let out = check(&p, true);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("particle.poisson_ratio") && err.contains("line 4"),
        "{err}"
    );
}

#[test]
fn the_old_particles_table_is_read_with_a_deprecation_message() {
    let dir = tempfile::tempdir().unwrap();
    let old = dir.path().join("old.toml");
    let new = dir.path().join("new.toml");
    std::fs::write(&old, "[particles]\nadhesion_number = 3.0\n").unwrap();
    std::fs::write(&new, "[particle]\nadhesion_number = 3.0\n").unwrap();
    let (a, b) = (check(&old, false), check(&new, false));
    assert_eq!((a.status.code(), b.status.code()), (Some(0), Some(0)));
    assert!(String::from_utf8_lossy(&a.stderr).contains(PARTICLES_DEPRECATED));
    assert!(!String::from_utf8_lossy(&b.stderr).contains("deprecated"));
    assert_eq!(a.stdout, b.stdout, "the same case either way");
}

/// JKR chosen in a DNS case file reaches the DEM solver: the strongly adhesive cube stays whole,
/// the run reports the A of its surface energy, and the real contact stiffness of JKR makes
/// more particle sub-steps than the soft spring of Gu et al. at the same A.
#[test]
fn jkr_from_a_dns_case_file_runs() {
    let dir = tempfile::tempdir().unwrap();
    let cube = write_cube(dir.path());
    let run_case = |particle: &str, name: &str| {
        let case = Case::from_toml(&tiny_text(&cube, particle), name).unwrap();
        let r = run(
            &case,
            &RunOptions {
                out: dir.path().join(name),
                ..Default::default()
            },
            &mut NoProgress,
        )
        .unwrap()
        .unwrap();
        eprintln!("{name}: {r:?}");
        (case, r)
    };
    let (case, jkr) = run_case(
        "[particle]\ncohesion = \"jkr\"\nsurface_energy = 0.5\nyoungs_modulus = 1e8\npoisson_ratio = 0.3",
        "jkr",
    );
    assert_eq!(case.particle.cohesion, Cohesion::Jkr);
    assert_eq!(jkr.outcome, "none", "{jkr:?}");
    let a = gtab::model::groups::hamaker_from_surface_energy(
        0.5,
        gtab::model::groups::SURFACE_ENERGY_DISTANCE,
    );
    assert!((jkr.hamaker / a - 1.0).abs() < 1e-12, "{jkr:?}");
    let (_, gu) = run_case(
        &format!("[particle]\ncohesion = \"gu\"\nhamaker = {a:e}"),
        "gu",
    );
    assert_eq!(gu.fluid_steps, jkr.fluid_steps);
    assert!(
        jkr.particle_substeps > 2 * gu.particle_substeps,
        "JKR {} vs Gu {} sub-steps",
        jkr.particle_substeps,
        gu.particle_substeps
    );
}
