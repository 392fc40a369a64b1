//! One run per build folder at a time.

use std::fs::{self, File, TryLockError};
use std::path::Path;
use std::thread;
use std::time::{Duration, Instant};

use crate::error::PipelineError;

/// Held for the whole run; the OS releases it when the process ends, even
/// on `kill -9`, so there is never a stale lock to clean up.
pub struct BuildLock {
    _file: File,
}

impl BuildLock {
    /// Take the lock of `build`; when another run holds it, fail with
    /// [`PipelineError::Busy`], or wait for it when `wait` is set.
    pub fn acquire(build: &Path, wait: bool) -> Result<Self, PipelineError> {
        fs::create_dir_all(build).map_err(PipelineError::io(build))?;
        let path = build.join(".lock");
        let file = File::options()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(PipelineError::io(&path))?;
        match try_lock_briefly(&file) {
            Ok(()) => Ok(Self { _file: file }),
            Err(TryLockError::WouldBlock) if wait => {
                eprintln!(
                    "waiting for another gesture run to release {}",
                    path.display()
                );
                file.lock().map_err(PipelineError::io(&path))?;
                Ok(Self { _file: file })
            }
            Err(TryLockError::WouldBlock) => Err(PipelineError::Busy {
                build: build.to_path_buf(),
            }),
            Err(TryLockError::Error(e)) => Err(PipelineError::Io { path, source: e }),
        }
    }
}

/// How long a lock seen as held is retried before the folder counts as busy.
const SETTLE: Duration = Duration::from_millis(500);

/// `try_lock`, retried for [`SETTLE`]. An flock belongs to the open file, and
/// a process that forks (any thread spawning a child) lends the child a copy
/// of every descriptor until the child's exec closes it. A lock dropped in that
/// window stays held for a moment, and an immediate rerun in the same process
/// would be refused although no other run exists.
fn try_lock_briefly(file: &File) -> Result<(), TryLockError> {
    let start = Instant::now();
    loop {
        match file.try_lock() {
            Err(TryLockError::WouldBlock) if start.elapsed() < SETTLE => {
                thread::sleep(Duration::from_millis(5));
            }
            other => return other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_lock_on_the_same_folder_is_refused_until_the_first_is_dropped() {
        let d = tempfile::tempdir().unwrap();
        let first = BuildLock::acquire(d.path(), false).unwrap();
        let e = BuildLock::acquire(d.path(), false).err().unwrap();
        assert!(matches!(e, PipelineError::Busy { .. }));
        assert!(e.to_string().contains("another gesture run"));
        drop(first);
        BuildLock::acquire(d.path(), false).unwrap();
    }
}
