//! `gtab bench fluid`: wall time of one full fluid step (convection, viscous stress, forcing,
//! FFT projection) on a forced turbulent field.

use crate::dns::fluid::spinup;
use crate::dns::fluid::{CouplingSource, FluidParams, FluidSolver, Grid, PhaseTimes};

/// Arguments of `gtab bench fluid`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Cells per direction.
    #[arg(long, default_value_t = 64)]
    pub grid: usize,
    /// Timed steps (after 3 warm-up steps).
    #[arg(long, default_value_t = 10)]
    pub steps: usize,
    /// Worker threads (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// The porous step of the dispersed state: alpha < 1 on every cell (a background solid
    /// fraction of about 1e-3, varying in space and from step to step) and a non-zero F_inter
    /// on every face, so every plane takes the two-way path (alpha u, div u, grad div u,
    /// d alpha/dt, u = q / alpha), as when fragments span the mesh.
    #[arg(long)]
    pub porous: bool,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gtab bench fluid`.
pub fn run(args: Args) -> anyhow::Result<()> {
    if args.steps == 0 {
        anyhow::bail!("--steps must be >= 1");
    }
    crate::util::threads::with_threads(args.threads, || {
        let grid = Grid::new(args.grid, 8e-3)?;
        let params = FluidParams::default();
        let mut solver = FluidSolver::new(&grid, &params)?;
        let mut state = spinup::initial_state(&mut solver, 1, 2.0);
        let porous = args.porous.then(|| PorousSource::new(&grid));
        if let Some(p) = &porous {
            state.alpha.copy_from_slice(&p.alpha[1]);
            solver.forget_cached_means();
        }
        let source = |i: usize| match &porous {
            Some(p) => p.source(i),
            None => CouplingSource::none(),
        };
        let mut dt = solver.stable_dt(&state, None);
        for i in 0..3 {
            let r = solver.step(&mut state, &source(i), dt)?;
            dt = solver.stable_dt_from_speeds(r.speeds(), None);
        }
        let mut phases = PhaseTimes::default();
        let cpu0 = process_cpu_seconds();
        let t0 = std::time::Instant::now();
        for i in 0..args.steps {
            let r = solver.step(&mut state, &source(i + 3), dt)?;
            // The CFL bound from the maxima the step measured (no extra pass over the field).
            dt = solver.stable_dt_from_speeds(r.speeds(), None);
            let p = r.times;
            phases.setup += p.setup;
            phases.momentum += p.momentum;
            phases.update += p.update;
            phases.poisson_rhs += p.poisson_rhs;
            phases.fft += p.fft;
            phases.projection += p.projection;
        }
        let wall = t0.elapsed().as_secs_f64();
        let cpu = match (cpu0, process_cpu_seconds()) {
            (Some(a), Some(b)) => Some((b - a) / args.steps as f64),
            _ => None,
        };
        let s = args.steps as f64;
        let per = wall / s;
        let threads = rayon::current_num_threads();
        let cells = grid.cells() as f64;
        let scale = |x: f64| x / s;
        let mean = PhaseTimes {
            setup: scale(phases.setup),
            momentum: scale(phases.momentum),
            update: scale(phases.update),
            poisson_rhs: scale(phases.poisson_rhs),
            fft: scale(phases.fft),
            projection: scale(phases.projection),
        };
        let cps = cells / per;
        if args.json {
            let j = serde_json::json!({
                "grid": args.grid,
                "porous": args.porous,
                "cells": grid.cells(),
                "steps": args.steps,
                "threads": threads,
                "seconds_per_step": per,
                "cell_steps_per_second": cps,
                "cell_steps_per_second_per_thread": cps / threads as f64,
                "phase_seconds_per_step": mean,
                "fft_fraction": mean.fft / mean.total(),
                "cpu_seconds_per_step": cpu,
                "cell_steps_per_cpu_second": cpu.map(|c| cells / c),
            });
            println!("{}", serde_json::to_string_pretty(&j)?);
        } else {
            println!(
                "{}^3{}, {} threads: {:.4e} s/step, {:.3e} cell-steps/s ({:.3e} per thread); FFT {:.0} %, momentum {:.0} %",
                args.grid,
                if args.porous { " porous" } else { "" },
                threads,
                per,
                cps,
                cps / threads as f64,
                100.0 * mean.fft / mean.total(),
                100.0 * mean.momentum / mean.total()
            );
        }
        Ok(())
    })
}

/// The coupling source of `--porous`: two alpha fields the steps alternate between (so
/// alpha^{n+1} != alpha^n everywhere) and a smooth F_inter, both non-trivial on every cell.
struct PorousSource {
    alpha: [Vec<f64>; 2],
    f_inter: [Vec<f64>; 3],
}

impl PorousSource {
    /// Solid fraction ~1e-3 (a dispersed state's filtered background), F_inter ~0.1 m/s^2.
    fn new(grid: &Grid) -> Self {
        let n = grid.n;
        let phase = |c: usize, shift: f64| {
            let [i, j, k] = crate::dns::fluid::grid::split_index(n, c);
            let t = std::f64::consts::TAU / n as f64;
            (t * i as f64 + shift).sin() * (t * j as f64).cos() + (t * k as f64 + shift).cos()
        };
        let field = |shift: f64, amp: f64, base: f64| -> Vec<f64> {
            (0..grid.cells())
                .map(|c| base + amp * phase(c, shift))
                .collect()
        };
        Self {
            alpha: [field(0.0, 4e-4, 0.999), field(0.05, 4e-4, 0.999)],
            f_inter: [
                field(0.3, 0.1, 0.0),
                field(0.7, 0.1, 0.0),
                field(1.1, 0.1, 0.0),
            ],
        }
    }

    /// The source of step `i`: alpha^{n+1} the other of the two fields.
    fn source(&self, i: usize) -> CouplingSource<'_> {
        CouplingSource {
            alpha_new: Some(&self.alpha[i % 2]),
            f_inter: Some([&self.f_inter[0], &self.f_inter[1], &self.f_inter[2]]),
            ..CouplingSource::default()
        }
    }
}

/// CPU time (user + system) of the whole process from /proc/self/stat (Linux; None elsewhere).
/// On a shared machine it measures the work done better than the wall clock.
fn process_cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/self/stat").ok()?;
    let rest = &s[s.rfind(')')? + 2..];
    let f: Vec<&str> = rest.split_whitespace().collect();
    // Fields after the command: state is field 3; utime and stime are fields 14 and 15.
    let ut: f64 = f.get(11)?.parse().ok()?;
    let st: f64 = f.get(12)?.parse().ok()?;
    Some((ut + st) / 100.0)
}
