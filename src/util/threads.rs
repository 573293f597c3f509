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
