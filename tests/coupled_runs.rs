//! Whole coupled runs on a tiny case: outcomes at the cohesion extremes, restart, threads.
//!
//! The case: a 27-particle cube of touching particles (3 x 3 x 3, d_p = 20 um) in forced
//! turbulence on 16^3 cells in a box of 100 d_p, released after a short hold.

mod common;

use common::write_cube;
use gtab::dns::run::case::Case;
use gtab::dns::run::output::RunResult;
use gtab::dns::run::{RunOptions, run};
use gtab::util::progress::NoProgress;
use std::path::Path;

fn tiny_case(dir: &Path, cohesion: &str, end_tau_f: f64) -> Case {
    tiny_case_with(dir, cohesion, end_tau_f, "")
}

/// [`tiny_case`] with more `[protocol]` lines.
fn tiny_case_with(dir: &Path, cohesion: &str, end_tau_f: f64, protocol: &str) -> Case {
    let cube = write_cube(dir);
    let text = format!(
        "[flow]\ngrid = 16\nbox_over_dp = 100\n[turbulence]\nre_lambda = 15\nseed = 3\n\
         [particle]\n{cohesion}\n\
         [aggregate]\ndiameter_over_dp = 3\nfile = \"{}\"\n\
         [protocol]\nhold_eddy_times = 0.05\nend_tau_f = {end_tau_f}\nstop_fraction = 0.5\n{protocol}\n\
         [diagnostics]\nclump_measure = \"cluster\"\n\
         [output]\ncheckpoint_every = 10\n",
        cube.display()
    );
    Case::from_toml(&text, "tiny").unwrap()
}

fn strip_wall(r: &RunResult) -> RunResult {
    RunResult {
        wall_seconds: 0.0,
        wall_fluid: 0.0,
        wall_coupling: 0.0,
        wall_particles: 0.0,
        ..r.clone()
    }
}

#[test]
fn no_cohesion_breaks_at_once_and_strong_cohesion_never() {
    let dir = tempfile::tempdir().unwrap();
    let loose = tiny_case(dir.path(), "cohesion = \"none\"", 40.0);
    let out = dir.path().join("loose");
    let r = run(
        &loose,
        &RunOptions {
            out: out.clone(),
            ..Default::default()
        },
        &mut NoProgress,
    )
    .unwrap()
    .unwrap();
    eprintln!("no cohesion: {r:?}");
    assert_eq!(r.outcome, "instantaneous", "{r:?}");
    assert_eq!(r.t_br, Some(0.0));
    assert!(r.breakup_rate > 0.0);
    assert!(out.join("timeseries.csv").exists() && out.join("result.json").exists());

    let sticky = tiny_case(dir.path(), "hamaker = 1e-17", 20.0);
    let out = dir.path().join("sticky");
    let r = run(
        &sticky,
        &RunOptions {
            out,
            ..Default::default()
        },
        &mut NoProgress,
    )
    .unwrap()
    .unwrap();
    eprintln!("strong cohesion: {r:?}");
    assert_eq!(r.outcome, "none", "{r:?}");
    assert_eq!(r.t_br, None);
    assert_eq!(r.breakup_rate, 0.0);
    assert!(r.ad > 100.0);
}

#[test]
fn restarted_run_ends_with_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let case = tiny_case(dir.path(), "adhesion_number = 20.0", 6.0);
    let a = dir.path().join("a");
    let ra = run(
        &case,
        &RunOptions {
            out: a.clone(),
            ..Default::default()
        },
        &mut NoProgress,
    )
    .unwrap()
    .unwrap();
    let b = dir.path().join("b");
    let first = run(
        &case,
        &RunOptions {
            out: b.clone(),
            restart: false,
            max_steps: Some(20),
        },
        &mut NoProgress,
    )
    .unwrap();
    assert!(
        first.is_none(),
        "the interrupted run must stop before its end"
    );
    let rb = run(
        &case,
        &RunOptions {
            out: b.clone(),
            restart: true,
            max_steps: None,
        },
        &mut NoProgress,
    )
    .unwrap()
    .unwrap();
    assert!(ra.fluid_steps > 20, "{}", ra.fluid_steps);
    assert_eq!(strip_wall(&ra), strip_wall(&rb));
    assert_eq!(
        std::fs::read_to_string(a.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(b.join("timeseries.csv")).unwrap()
    );
}

/// Runs `case` into `out` to its end (continuing its checkpoint if `restart`).
fn run_to_end(case: &Case, out: &Path, restart: bool) -> RunResult {
    let opts = RunOptions {
        out: out.to_path_buf(),
        restart,
        max_steps: None,
    };
    run(case, &opts, &mut NoProgress).unwrap().unwrap()
}

#[test]
fn finished_run_restarted_with_a_later_end_goes_on() {
    let dir = tempfile::tempdir().unwrap();
    let long = tiny_case(dir.path(), "adhesion_number = 20.0", 6.0);
    let short = tiny_case(dir.path(), "adhesion_number = 20.0", 3.0);
    let (a, b) = (dir.path().join("a"), dir.path().join("b"));
    let ra = run_to_end(&long, &a, false);
    let rs = run_to_end(&short, &b, false);
    assert!(rs.fluid_steps < ra.fluid_steps);
    // Restarted with its own end, a finished run only reports again.
    assert_eq!(strip_wall(&run_to_end(&short, &b, true)), strip_wall(&rs));
    // With the later end it goes on, to the result of the run made to that end at once.
    let rb = run_to_end(&long, &b, true);
    assert_eq!(strip_wall(&ra), strip_wall(&rb));
    assert_eq!(
        std::fs::read_to_string(a.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(b.join("timeseries.csv")).unwrap()
    );
}

#[test]
fn surface_stress_release_waits_for_its_stress() {
    let dir = tempfile::tempdir().unwrap();
    let cohesion = "adhesion_number = 20.0";
    let plain = tiny_case(dir.path(), cohesion, 2.0);
    let r0 = run_to_end(&plain, &dir.path().join("plain"), false);
    // The shell stress lies within 99 % of the domain stress: released at the end of the hold,
    // the same run as the plain one.
    let shell = tiny_case_with(
        dir.path(),
        cohesion,
        2.0,
        "release = \"surface_stress\"\nrelease_tolerance = 0.99",
    );
    let r1 = run_to_end(&shell, &dir.path().join("shell"), false);
    assert_eq!(strip_wall(&r0), strip_wall(&r1));
    // A tolerance no stress meets: the hold goes on for release_max_eddy_times more.
    let wait = tiny_case_with(
        dir.path(),
        cohesion,
        2.0,
        "release = \"surface_stress\"\nrelease_stress = \"particles\"\n\
         release_tolerance = 1e-9\nrelease_max_eddy_times = 0.1",
    );
    let r2 = run_to_end(&wait, &dir.path().join("wait"), false);
    assert!(
        r2.fluid_steps > r0.fluid_steps,
        "{} vs {}",
        r2.fluid_steps,
        r0.fluid_steps
    );
}

#[test]
fn one_and_two_threads_give_the_same_result() {
    let dir = tempfile::tempdir().unwrap();
    let case = tiny_case(dir.path(), "adhesion_number = 20.0", 4.0);
    let go = |threads: usize, name: &str| {
        let out = dir.path().join(name);
        gtab::util::threads::with_threads(threads, || {
            run(
                &case,
                &RunOptions {
                    out,
                    ..Default::default()
                },
                &mut NoProgress,
            )
            .unwrap()
            .unwrap()
        })
    };
    let r1 = go(1, "t1");
    let r2 = go(2, "t2");
    assert_eq!(strip_wall(&r1), strip_wall(&r2));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("t1/timeseries.csv")).unwrap(),
        std::fs::read_to_string(dir.path().join("t2/timeseries.csv")).unwrap()
    );
}
