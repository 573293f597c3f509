//! `gtab bench dem`: particle sub-steps per second of a packed aggregate with contacts,
//! friction and Gu et al. cohesion (a full second-order sub-step, all forces).

use crate::dns::dem::packing::{Aggregate, PackParams, pack};
use crate::dns::dem::{Cohesion, DemParams, DemSolver, NoExternalForce, ParticleSet};
use crate::util::progress::NoProgress;
use anyhow::Context;
use rand::{RngExt, SeedableRng};
use std::path::PathBuf;

/// Arguments of `gtab bench dem`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The aggregate (JSON from `gtab pack`, or `x y z` lines in metres). Without it, a
    /// 682-particle aggregate is packed first (slow: pack once and pass the file).
    #[arg(long)]
    pub aggregate: Option<PathBuf>,
    /// Diameter (m) for an xyz aggregate.
    #[arg(
        long = "particle-diameter",
        alias = "diameter",
        default_value_t = 20e-6
    )]
    pub diameter: f64,
    /// Density (kg/m^3) for an xyz aggregate.
    #[arg(long = "particle-density", alias = "density", default_value_t = 2650.0)]
    pub density: f64,
    /// Hamaker constant A (J) of the Gu et al. cohesion.
    #[arg(long, default_value_t = 1e-20)]
    pub hamaker: f64,
    /// Number of sub-steps to time.
    #[arg(long, default_value_t = 2000)]
    pub steps: u64,
    /// Threads (0 = all cores; at most 4 x the cores).
    #[arg(long, default_value_t = 0, value_parser = crate::util::threads::parse_threads)]
    pub threads: usize,
    /// Copies of the aggregate on a cubic lattice, side by side without touching (for the
    /// scaling in N_p): 1, 8, 27...; the copies' particles are interleaved in memory order
    /// as a single set.
    #[arg(long, default_value_t = 1)]
    pub copies: usize,
    /// Speed (m/s) of the seeded random velocities given to the particles, so that contacts
    /// slide and the neighbour list is rebuilt now and then.
    #[arg(long, default_value_t = 1e-3)]
    pub agitation: f64,
    /// Listed pairs from which the pair forces use the thread pool (the solver's default when
    /// absent; 0 always uses it): to compare the serial and the parallel path.
    #[arg(long)]
    pub parallel_min_pairs: Option<usize>,
    /// Print the result as JSON.
    #[arg(long)]
    pub json: bool,
}

/// Runs `gtab bench dem`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let agg = match &args.aggregate {
        Some(p) => Aggregate::load(p, args.diameter, args.density)
            .with_context(|| "gtab bench dem: --aggregate")?,
        None => pack(&PackParams::default(), &mut NoProgress).context("gtab bench dem: packing")?,
    };
    anyhow::ensure!(args.copies >= 1, "gtab bench dem: --copies must be >= 1");
    anyhow::ensure!(args.steps >= 1, "gtab bench dem: --steps must be >= 1");
    // Neighbours close in memory, as `gtab pack` writes them (a permutation of an xyz file).
    let mut agg = agg;
    agg.sort_spatially();
    let set = replicate(&agg, args.copies, args.agitation)?;
    let params = DemParams {
        cohesion: Cohesion::Gu,
        hamaker: args.hamaker,
        ..DemParams::default()
    };
    params.validate().context("gtab bench dem: --hamaker")?;
    let threads = args.threads;
    let (seconds, report, n, dt, cpu_seconds) =
        crate::util::threads::with_threads(threads, || -> anyhow::Result<_> {
            let mut set = set;
            let mut solver = DemSolver::new(params, &set, None)?;
            if let Some(p) = args.parallel_min_pairs {
                solver.set_parallel_min_pairs(p);
            }
            let dt = solver.step_bound(&set, &NoExternalForce);
            // Warm-up: first neighbour build and page faults.
            solver.advance(&mut set, 20.0 * dt, &NoExternalForce)?;
            let cpu0 = process_cpu_seconds();
            let start = std::time::Instant::now();
            let report = solver.advance(&mut set, args.steps as f64 * dt, &NoExternalForce)?;
            let cpu = process_cpu_seconds().zip(cpu0).map(|(b, a)| b - a);
            Ok((start.elapsed().as_secs_f64(), report, set.len(), dt, cpu))
        })?;
    let used_threads = if threads == 0 {
        rayon::current_num_threads()
    } else {
        threads
    };
    let rate = report.substeps as f64 * n as f64 / seconds;
    let out = serde_json::json!({
        "particles": n,
        "sub_steps": report.substeps,
        "dt_p": dt,
        "threads": used_threads,
        "seconds": seconds,
        "particle_sub_steps_per_second": rate,
        "particle_sub_steps_per_second_per_thread": rate / used_threads as f64,
        "pairs_per_particle": report.interacting_pairs as f64 / n as f64,
        "listed_pairs_per_particle": report.listed_pairs as f64 / n as f64,
        "neighbour_builds": report.neighbour_builds,
        "cpu_seconds": cpu_seconds,
        "particle_sub_steps_per_cpu_second": cpu_seconds.map(|c| report.substeps as f64 * n as f64 / c),
        "max_overlap_over_dp": report.max_overlap_over_dp,
    });
    if args.json {
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{n} particles, {} sub-steps on {used_threads} thread(s): {:.3e} particle sub-steps/s ({:.2} interacting pairs per particle, {} neighbour builds)",
            report.substeps,
            rate,
            report.interacting_pairs as f64 / n as f64,
            report.neighbour_builds
        );
    }
    Ok(())
}

/// `copies` (rounded up to a cube) copies of the aggregate, spaced by its extent plus 2 d_p,
/// with seeded random velocities of magnitude `agitation`.
pub fn replicate(agg: &Aggregate, copies: usize, agitation: f64) -> anyhow::Result<ParticleSet> {
    let m = (copies as f64).cbrt().round().max(1.0) as usize;
    let m = if m * m * m < copies { m + 1 } else { m };
    let extent = agg
        .positions
        .iter()
        .flat_map(|x| x.iter().map(|c| c.abs()))
        .fold(0.0, f64::max);
    let spacing = 2.0 * extent + 2.0 * agg.d_p;
    let mut pos = Vec::with_capacity(copies * agg.len());
    'outer: for a in 0..m {
        for b in 0..m {
            for c in 0..m {
                if pos.len() >= copies * agg.len() {
                    break 'outer;
                }
                let o = [a as f64 * spacing, b as f64 * spacing, c as f64 * spacing];
                pos.extend(
                    agg.positions
                        .iter()
                        .map(|x| [x[0] + o[0], x[1] + o[1], x[2] + o[2]]),
                );
            }
        }
    }
    let mut set = ParticleSet::equal_spheres(pos, agg.d_p, agg.rho_p)?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    for v in &mut set.vel {
        for c in v.iter_mut() {
            *c = agitation * (2.0 * rng.random::<f64>() - 1.0);
        }
    }
    Ok(set)
}

/// CPU time (user + system) of this process so far, s, from /proc/self/stat (Linux; None
/// elsewhere). On a shared machine this measures the work better than the wall clock.
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    // USER_HZ is 100 on Linux.
    Some((utime + stime) / 100.0)
}
