//! Command-line conventions: `-` for stdin and stdout, ids copied under their own column name,
//! one spelling per concept with the old ones still accepted, shell completions, the man page,
//! `--version` with the commit, and progress lines in a log (stderr not a terminal).

mod common;

use std::io::{ErrorKind, Write};
use std::process::{Command, Stdio};

fn gtab() -> Command {
    Command::new(env!("CARGO_BIN_EXE_gtab"))
}

fn ok(cmd: &mut Command) -> (String, String) {
    let out = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{err}");
    (String::from_utf8(out.stdout).unwrap(), err)
}

const CELLS: &str = "id,k,epsilon\nleft,1.0,5000\nright,2.0,6000\n";

#[test]
fn predict_reads_stdin_and_writes_stdout_with_the_id_column_named_as_given() {
    let (success, stdout, stderr) = piped(&["predict", "--cells", "-", "--output", "-"], CELLS);
    assert!(success, "{stderr}");
    let mut lines = stdout.lines();
    let header = lines.next().unwrap();
    assert!(header.starts_with("id,regime,t_br,"), "{stdout}");
    assert!(lines.next().unwrap().starts_with("left,"), "{stdout}");
    assert!(lines.next().unwrap().starts_with("right,"), "{stdout}");
    assert_eq!(lines.next(), None, "only CSV on stdout: {stdout}");
    assert!(
        stderr.contains("2 cells -> -"),
        "the summary goes to stderr: {stderr}"
    );
    assert!(!std::path::Path::new("-").exists(), "no file named `-`");

    // the same through files, with the canonical --out: identical CSV
    let dir = tempfile::tempdir().unwrap();
    let cells = dir.path().join("cells.csv");
    std::fs::write(&cells, CELLS).unwrap();
    let file = dir.path().join("out.csv");
    ok(gtab()
        .args(["predict", "--cells"])
        .arg(&cells)
        .arg("--out")
        .arg(&file));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), stdout);
    // a `cell` column stays `cell`; without an id column rows are numbered under `cell`
    std::fs::write(&cells, "cell,k,epsilon\na,1.0,5000\n").unwrap();
    ok(gtab()
        .args(["predict", "--cells"])
        .arg(&cells)
        .arg("--output")
        .arg(&file));
    assert!(
        std::fs::read_to_string(&file)
            .unwrap()
            .starts_with("cell,regime,")
    );
    std::fs::write(&cells, "k,epsilon\n1.0,5000\n").unwrap();
    ok(gtab()
        .args(["predict", "--cells"])
        .arg(&cells)
        .arg("--output")
        .arg(&file));
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(
        text.starts_with("cell,regime,") && text.contains("\n0,"),
        "{text}"
    );
}

#[test]
fn old_spellings_are_hidden_aliases_of_one_name_per_concept() {
    // --nu and --kinematic-viscosity give the same prediction
    let base = ["predict", "--json", "--k", "1.0", "--epsilon", "5000"];
    let (a, _) = ok(gtab().args(base).args(["--kinematic-viscosity", "2e-5"]));
    let (b, _) = ok(gtab().args(base).args(["--nu", "2e-5"]));
    let (c, _) = ok(gtab().args(base));
    assert_eq!(a, b);
    assert_ne!(a, c, "the viscosity must matter");
    // help shows one spelling only
    let (help, _) = ok(gtab().args(["turbulence", "--help"]));
    assert!(
        help.contains("--kinematic-viscosity") && !help.contains("--nu "),
        "{help}"
    );
    let (help, _) = ok(gtab().args(["pack", "--help"]));
    assert!(
        help.contains("--particle-diameter") && !help.contains("--diameter "),
        "{help}"
    );
    let (help, _) = ok(gtab().args(["predict", "--help"]));
    assert!(
        help.contains("--out <OUT.csv>") && !help.contains("--output "),
        "{help}"
    );
}

#[test]
fn completions_man_page_and_version() {
    let (bash, _) = ok(gtab().args(["completions", "bash"]));
    assert!(
        bash.contains("_gtab") && bash.contains("simulate"),
        "{bash}"
    );
    let (zsh, _) = ok(gtab().args(["completions", "zsh"]));
    assert!(zsh.starts_with("#compdef gtab"), "{zsh}");
    let (man, _) = ok(gtab().arg("man"));
    assert!(
        man.contains(".TH gtab 1") && man.contains("predict"),
        "{man}"
    );
    let dir = tempfile::tempdir().unwrap();
    ok(gtab().args(["man", "--out"]).arg(dir.path()));
    for page in ["gtab.1", "gtab-predict.1", "gtab-simulate.1"] {
        assert!(dir.path().join(page).exists(), "{page}");
    }
    let (v, _) = ok(gtab().arg("--version"));
    assert!(
        v.starts_with(&format!("gtab {} (commit ", env!("CARGO_PKG_VERSION"))),
        "{v}"
    );
    let bad = gtab().args(["completions", "cmd.exe"]).output().unwrap();
    assert_eq!(bad.status.code(), Some(2));
}

#[test]
fn simulate_off_a_terminal_logs_each_phase() {
    let dir = tempfile::tempdir().unwrap();
    let cube = common::write_cube(dir.path());
    let case = dir.path().join("tiny.toml");
    std::fs::write(
        &case,
        format!(
            "[flow]\ngrid = 16\nbox_over_dp = 100\n[turbulence]\nre_lambda = 15\nseed = 3\n\
             [particles]\nhamaker = 1e-17\n\
             [aggregate]\ndiameter_over_dp = 3\nfile = \"{}\"\n\
             [protocol]\nhold_eddy_times = 0.05\nend_tau_f = 2\n\
             [diagnostics]\nclump_measure = \"cluster\"\n\
             [output]\nvtk_every_tau_f = 0\n",
            cube.display()
        ),
    )
    .unwrap();
    let out = dir.path().join("out");
    let (_, err) = ok(gtab()
        .args(["simulate", "--threads", "1", "--log-interval", "0"])
        .arg(&case)
        .arg("--out")
        .arg(&out));
    let lines: Vec<&str> = err.lines().filter(|l| l.starts_with("gtab [")).collect();
    let has = |s: &str| lines.iter().any(|l| l.contains(s));
    assert!(has("hold start: 0.000 of 0.050 eddy times"), "{err}");
    assert!(has("hold at:") && has("steps/s") && has("ETA"), "{err}");
    assert!(has("released start: 0.000 of 2.000 tau_f"), "{err}");
    assert!(has("released at:") && has("N_c = 27"), "{err}");
    assert!(has("released done"), "{err}");
    // with --json the result alone on stdout, and the log still on stderr (a batch job's)
    let (json, err) = ok(gtab()
        .args(["simulate", "--json", "--force", "--threads", "1"])
        .arg(&case)
        .arg("--out")
        .arg(&out));
    assert!(json.trim_start().starts_with('{') && json.trim_end().ends_with('}'));
    assert!(!json.contains("gtab ["), "{json}");
    assert!(
        err.contains("gtab [") && err.contains("released done"),
        "{err}"
    );
}

/// Runs `gtab ARGS` with `input` on stdin; returns (status ok, stdout, stderr).
fn piped(args: &[&str], input: &str) -> (bool, String, String) {
    let mut child = gtab()
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // a command refused before it reads its input may exit before the write ends: the pipe is
    // then closed, which is no failure of the command
    if let Err(e) = child.stdin.take().unwrap().write_all(input.as_bytes()) {
        assert_eq!(e.kind(), ErrorKind::BrokenPipe, "writing gtab's stdin: {e}");
    }
    let out = child.wait_with_output().unwrap();
    (
        out.status.success(),
        String::from_utf8(out.stdout).unwrap(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn calibrate_and_plot_take_several_datasets_as_one() {
    let root = env!("CARGO_MANIFEST_DIR");
    let grid = std::fs::read_to_string(format!("{root}/calibration/datasets/model_paper_grid.csv"))
        .unwrap();
    let lines: Vec<&str> = grid.lines().take(15).collect();
    let dir = tempfile::tempdir().unwrap();
    let write = |name: &str, rows: &[&str]| {
        let p = dir.path().join(name);
        let text: String = std::iter::once(lines[0])
            .chain(rows.iter().copied())
            .map(|l| format!("{l}\n"))
            .collect();
        std::fs::write(&p, text).unwrap();
        p.to_str().unwrap().to_string()
    };
    let (whole, a, b) = (
        write("whole.csv", &lines[1..]),
        write("a.csv", &lines[1..8]),
        write("b.csv", &lines[8..]),
    );
    let fit = |data: &[&str]| {
        let mut args = vec!["calibrate"];
        args.extend_from_slice(data);
        args.extend_from_slice(&["--out", "-"]);
        let (ok, out, err) = piped(&args, "");
        assert!(ok, "{err}");
        out
    };
    // the same rows in the same order give the same fit; the file names both sources
    let (one, two) = (fit(&[&whole]), fit(&[&a, &b]));
    let values = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("dataset ="))
            .map(String::from)
            .collect()
    };
    assert_eq!(values(&one), values(&two));
    assert!(two.contains("a.csv, ") && two.contains("b.csv"), "{two}");
    assert_ne!(fit(&[&a]), two, "the second file's rows count");
    // a missing second file is named
    let missing = dir.path().join("none.csv");
    let (ok, _, err) = piped(
        &["calibrate", &a, missing.to_str().unwrap(), "--out", "-"],
        "",
    );
    assert!(!ok && err.contains("none.csv"), "{err}");
    // the dataset figures draw both
    let out = dir.path().join("figs");
    let (ok, _, err) = piped(
        &["plot", "dataset", &a, &b, "--out", out.to_str().unwrap()],
        "",
    );
    assert!(ok, "{err}");
    assert!(out.join("regime_map.png").exists());
}

#[test]
fn calibrate_sensitivity_plot_and_simulate_read_dash_as_stdin() {
    let root = env!("CARGO_MANIFEST_DIR");
    let grid = std::fs::read_to_string(format!("{root}/calibration/datasets/model_paper_grid.csv"))
        .unwrap();
    let data: String = grid.lines().take(15).map(|l| format!("{l}\n")).collect();
    // calibrate: the dataset from stdin, the fit to stdout; it reads back as coefficients
    let (ok, fit, err) = piped(&["calibrate", "-", "--out", "-"], &data);
    assert!(ok, "{err}");
    assert!(fit.contains("c_k") && fit.contains("<stdin>"), "{fit}");
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("fit.toml");
    std::fs::write(&file, &fit).unwrap();
    let (ok, _, err) = piped(
        &[
            "predict",
            "--coefficients",
            file.to_str().unwrap(),
            "--json",
        ],
        "",
    );
    assert!(ok, "the fit on stdout loads as coefficients: {err}");
    let (ok, _, err) = piped(&["calibrate", "-", "--out", "-", "--json"], &data);
    assert!(!ok && err.contains("--json"), "{err}");
    // sensitivity of the model: the case from stdin
    let case = std::fs::read_to_string(format!("{root}/examples/case.toml")).unwrap();
    let ranges = format!("{root}/examples/sensitivity_ranges.toml");
    let (ok, out, err) = piped(
        &[
            "sensitivity",
            "--model",
            "--input",
            "-",
            "--ranges",
            &ranges,
            "--samples",
            "64",
            "--json",
        ],
        &case,
    );
    assert!(ok && out.contains("c_k"), "{err}");
    // two inputs from one stdin are refused, naming both
    let (ok, _, err) = piped(
        &["sensitivity", "--model", "--input", "-", "--ranges", "-"],
        &case,
    );
    assert!(
        !ok && err.contains("--input") && err.contains("--ranges"),
        "{err}"
    );
    // plot: the dataset from stdin
    let stem = dir.path().join("regime");
    let (ok, _, err) = piped(
        &["plot", "regime-map", "-", "--out", stem.to_str().unwrap()],
        &data,
    );
    assert!(ok, "{err}");
    assert!(dir.path().join("regime.png").exists());
    // sweep: the campaign from stdin, saved in the folder; its dataset then feeds calibrate
    let campaign = "name = \"stdin\"\nrunner = \"model\"\n[product]\n\
                    \"turbulence.re_lambda\" = [30.0, 64.0]\n\
                    \"aggregate.diameter_over_dp\" = [10.0]\n\"particle.ad_eta\" = [0.3, 1.0]\n";
    let sweep = dir.path().join("sweep");
    let (ok, _, err) = piped(&["sweep", "-", "--out", sweep.to_str().unwrap()], campaign);
    assert!(ok, "{err}");
    assert_eq!(
        std::fs::read_to_string(sweep.join("campaign.toml")).unwrap(),
        campaign
    );
    assert_eq!(
        std::fs::read_to_string(sweep.join("dataset.csv"))
            .unwrap()
            .lines()
            .count(),
        5
    );
    // simulate --check: the case from stdin, resolved
    let (ok, out, err) = piped(
        &["simulate", "-", "--check"],
        "[particle]\nadhesion_number = 3.0\n[fluid]\ndensity = 1.1\n",
    );
    assert!(ok, "{err}");
    assert!(
        out.contains("[fluid]") && out.contains("density = 1.1"),
        "{out}"
    );
}
