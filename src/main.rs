//! The `gtab` command-line program. Each subcommand lives in its own file under `src/cli/`.

use clap::{CommandFactory, Parser, Subcommand};
use gtab::cli;

#[derive(Parser)]
#[command(
    name = "gtab",
    version = concat!(env!("CARGO_PKG_VERSION"), " (commit ", env!("GTAB_GIT_COMMIT"), ")"),
    about = "Breakup of cohesive particle aggregates in turbulence: the G-TAB model, its DNS solver and its calibrator (Yao & Capecelatro, JFM 911 A10, 2021)"
)]
struct Cli {
    /// Off a terminal (Slurm, nohup, a pipe), seconds between two progress lines on stderr.
    #[arg(long, global = true, value_name = "SECONDS", default_value_t = cli::progress::DEFAULT_LOG_INTERVAL, value_parser = parse_interval)]
    log_interval: f64,
    #[command(subcommand)]
    command: Command,
}

fn parse_interval(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x >= 0.0 => Ok(x),
        _ => Err(format!("`{s}` is not a number of seconds >= 0")),
    }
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
    /// Write a fluid field or a coupled run's checkpoint as VTK ImageData (.vti) or HDF5 (.h5).
    Export(cli::export::Args),
    /// Total-effect Sobol indices of breakup time and rate (appendix A, figure 12).
    Sensitivity(Box<cli::sensitivity::Args>),
    /// The end-to-end main job: a small DNS campaign, the calibration and the plots.
    Pipeline(cli::pipeline::Args),
    /// Measure the speed of the solver's kernels.
    Bench(cli::bench::Args),
    /// Print a shell completion script (e.g. `gtab completions bash > /etc/bash_completion.d/gtab`).
    Completions {
        /// The shell.
        #[arg(value_enum)]
        shell: clap_complete::Shell,
    },
    /// Print the man page gtab(1) (roff; e.g. `gtab man > gtab.1 && man ./gtab.1`), or with
    /// `--out DIR` write it and one page per subcommand (gtab-predict.1, ...) into DIR.
    Man {
        /// Folder for gtab.1 and the subcommands' pages.
        #[arg(long, alias = "output", value_name = "DIR")]
        out: Option<std::path::PathBuf>,
    },
}

/// gtab(1) to stdout, or every page into `dir`.
fn man_pages(dir: Option<&std::path::Path>) -> anyhow::Result<()> {
    use anyhow::Context;
    let cmd = Cli::command();
    let Some(dir) = dir else {
        clap_mangen::Man::new(cmd).render(&mut std::io::stdout().lock())?;
        return Ok(());
    };
    std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    clap_mangen::generate_to(cmd, dir).with_context(|| format!("{}", dir.display()))?;
    Ok(())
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
    cli::progress::set_log_interval(cli.log_interval);
    let result = match cli.command {
        Command::Predict(a) => cli::predict::run(*a),
        Command::Turbulence(a) => cli::turbulence::run(a),
        Command::Pack(a) => cli::pack::run(a),
        Command::Simulate(a) => cli::simulate::run(a),
        Command::Calibrate(a) => cli::calibrate::run(a),
        Command::Sweep(a) => cli::sweep::run(a),
        Command::Collect(a) => cli::collect::run(a),
        Command::Plot(a) => cli::plot::run(a),
        Command::Export(a) => cli::export::run(a),
        Command::Sensitivity(a) => cli::sensitivity::run(*a),
        Command::Bench(a) => cli::bench::run(a),
        Command::Pipeline(a) => cli::pipeline::run(a),
        Command::Completions { shell } => {
            clap_complete::generate(shell, &mut Cli::command(), "gtab", &mut std::io::stdout());
            Ok(())
        }
        Command::Man { out } => man_pages(out.as_deref()),
    };
    if let Err(err) = result {
        eprintln!("error: {}", cli::error_text(&err));
        std::process::exit(cli::exit_code(&err));
    }
}
