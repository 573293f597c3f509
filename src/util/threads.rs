//! Running work on a rayon pool of a chosen size (`--threads T`).

/// Runs `f` on a fresh rayon pool with `threads` workers (0 = rayon's default, all cores).
pub fn with_threads<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    if threads == 0 {
        return f();
    }
    match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
        Ok(pool) => pool.install(f),
        Err(_) => f(),
    }
}

/// The most worker threads a `--threads` flag accepts, as a multiple of the cores: more only
/// adds switching (2000 threads took 6.8 s for 3 cells), and a typo such as 100000 would
/// spawn a thread per value and stall the machine.
pub const MAX_THREADS_PER_CORE: usize = 4;

/// The cores of this machine (1 if unknown).
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// clap's parser of `--threads T`: a whole number, 0 (all cores) up to
/// [`MAX_THREADS_PER_CORE`] x the cores; anything else is a usage error (exit 2).
pub fn parse_threads(s: &str) -> Result<usize, String> {
    let n: usize = s.trim().parse().map_err(|_| {
        format!(
            "`{}` is not a whole number of threads (0 = all cores)",
            crate::model::error::clip(s, 200)
        )
    })?;
    let cores = cores();
    let max = MAX_THREADS_PER_CORE * cores;
    if n > max {
        return Err(format!(
            "{n} is more than {MAX_THREADS_PER_CORE} x the {cores} cores of this machine \
             (at most {max}; 0 = all cores)"
        ));
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    #[test]
    fn threads_are_bounded_by_the_cores() {
        let max = super::MAX_THREADS_PER_CORE * super::cores();
        assert_eq!(super::parse_threads("0"), Ok(0));
        assert_eq!(super::parse_threads(&max.to_string()), Ok(max));
        let e = super::parse_threads(&(max + 1).to_string()).unwrap_err();
        assert!(e.contains("cores"), "{e}");
        assert!(super::parse_threads("-1").is_err());
        assert!(super::parse_threads("100000").is_err());
    }
}
