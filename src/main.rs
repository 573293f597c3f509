//! The `gtab` command-line program. Each subcommand lives in its own file under `src/cli/`.

use clap::{Parser, Subcommand};
use gtab::cli;

#[derive(Parser)]
#[command(
    name = "gtab",
    version,
    about = "Breakup of cohesive particle aggregates in turbulence: the G-TAB model, its DNS solver and its calibrator (Yao & Capecelatro, JFM 911 A10, 2021)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// G-TAB prediction of regime, time to breakup and breakup rate (one case or a CSV of cells).
    Predict(Box<cli::predict::Args>),
    /// Spin up forced homogeneous isotropic turbulence and save the stationary field.
    Turbulence(cli::turbulence::Args),
    /// Make an aggregate by centripetal packing.
    Pack(cli::pack::Args),
    /// Run a coupled Euler-Lagrange deagglomeration case.
    Simulate(cli::simulate::Args),
    /// Fit the G-TAB coefficients to a dataset of DNS results.
    Calibrate(cli::calibrate::Args),
    /// Run (or emit as a Slurm job array) the DNS cases of a campaign.
    Sweep(cli::sweep::Args),
    /// Gather the result.json files of a campaign into dataset.csv.
    Collect(cli::collect::Args),
    /// Make the figures from data files.
    Plot(cli::plot::Args),
    /// Total-effect Sobol indices of breakup time and rate (appendix A, figure 12).
    Sensitivity(Box<cli::sensitivity::Args>),
    /// The end-to-end main job: a small DNS campaign, the calibration and the plots.
    Pipeline(cli::pipeline::Args),
    /// Measure the speed of the solver's kernels.
    Bench(cli::bench::Args),
}

#[cfg(unix)]
unsafe extern "C" {
    fn signal(signum: i32, handler: usize) -> usize;
}

/// Dies quietly on a closed pipe (`gtab predict | head`) like other Unix tools, instead of
/// panicking in `println!`.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: SIGPIPE = 13 and SIG_DFL = 0 on every Unix Rust supports; setting the default
    // disposition has no other effect on the program.
    unsafe {
        signal(13, 0);
    }
}

fn main() {
    restore_sigpipe();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Predict(a) => cli::predict::run(*a),
        Command::Turbulence(a) => cli::turbulence::run(a),
        Command::Pack(a) => cli::pack::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Collect(a) => cli::collect::run(a),
        Command::Plot(a) => cli::plot::run(a),
        Command::Sensitivity(a) => cli::sensitivity::run(*a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Pipeline(a) => cli::pipeline::run(a),
    };
    if let Err(err) = result {
        eprintln!("error: {}", cli::error_text(&err));
        std::process::exit(cli::exit_code(&err));
    }
}
