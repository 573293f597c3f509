//! One writer per output folder: `gtab simulate` and `gtab sweep` hold DIR/.gtab.lock (holding
//! the process id) while they write there, so two runs into one folder cannot mix their files.

use std::path::{Path, PathBuf};

/// The lock file's name inside the folder.
pub const LOCK_FILE: &str = ".gtab.lock";

/// A held lock; dropped, it removes its file.
#[derive(Debug)]
pub struct DirLock {
    path: PathBuf,
}

/// Whether process `pid` is alive (where /proc says; elsewhere every holder is taken as alive).
fn alive(pid: u32) -> bool {
    let proc_ = Path::new("/proc");
    !proc_.is_dir() || proc_.join(pid.to_string()).exists()
}

impl DirLock {
    /// Takes the lock of `dir` (which must exist). A lock left by a process that is gone is
    /// taken over; one held by a live process is an error naming its pid and the lock file.
    pub fn acquire(dir: &Path) -> Result<DirLock, String> {
        let path = dir.join(LOCK_FILE);
        for _ in 0..3 {
            match std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(&path)
            {
                Ok(mut f) => {
                    use std::io::Write;
                    writeln!(f, "{}", std::process::id())
                        .map_err(|e| format!("{}: {e}", path.display()))?;
                    return Ok(DirLock { path });
                }
                Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => {
                    let text = std::fs::read_to_string(&path).unwrap_or_default();
                    match text.trim().parse::<u32>() {
                        Ok(pid) if pid != std::process::id() && alive(pid) => {
                            return Err(format!(
                                "{} is in use by another gtab (pid {pid}, lock file {}): wait \
                                 for it to finish, or choose another output folder",
                                dir.display(),
                                path.display()
                            ));
                        }
                        // Stale (its process is gone) or unreadable: take it over.
                        _ => {
                            let _ = std::fs::remove_file(&path);
                        }
                    }
                }
                Err(e) => return Err(format!("{}: {e}", path.display())),
            }
        }
        Err(format!("{}: cannot take the lock", path.display()))
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.path);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_live_holder_is_named_and_a_stale_lock_is_taken_over() {
        let dir = tempfile::tempdir().unwrap();
        let first = DirLock::acquire(dir.path()).unwrap();
        // Our own pid counts as ours: a second holder in this process is told apart by pid 1.
        std::fs::write(dir.path().join(LOCK_FILE), "1\n").unwrap();
        let e = DirLock::acquire(dir.path()).unwrap_err();
        assert!(e.contains("pid 1") && e.contains(LOCK_FILE), "{e}");
        std::fs::write(dir.path().join(LOCK_FILE), "4294967295\n").unwrap();
        drop(first);
        std::fs::write(dir.path().join(LOCK_FILE), "4294967295\n").unwrap();
        let lock = DirLock::acquire(dir.path()).unwrap();
        drop(lock);
        assert!(!dir.path().join(LOCK_FILE).exists());
    }
}
