//! One writer per directory: an advisory lock (`flock`) on `<dir>/.lock`, held for as long as a
//! [`DirLock`] lives. The file names the holder (PID and command) for the error a second
//! process gets. The kernel drops the lock when its holder dies, SIGKILL included, so a stale
//! `.lock` file never blocks a restart.

use crate::EpisodeError;
use std::fs::{File, OpenOptions};
use std::io::{Read, Seek, Write};
use std::path::{Path, PathBuf};

/// A held directory lock; released on drop.
#[derive(Debug)]
pub struct DirLock {
    file: File,
    path: PathBuf,
}

/// What to do when another process holds the lock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Contention {
    /// Fail at once with [`EpisodeError::Locked`] (a run directory has one writer).
    Fail,
    /// Wait for the holder to finish (a dataset several runs fill and read), saying so on
    /// standard error.
    Wait,
}

impl DirLock {
    /// Locks `dir` (created if missing) for this process, writing `what` (e.g. the command)
    /// into the lock file.
    pub fn acquire(dir: &Path, what: &str, contention: Contention) -> Result<Self, EpisodeError> {
        std::fs::create_dir_all(dir).map_err(|e| EpisodeError::io(dir, e))?;
        let path = dir.join(".lock");
        let io = |e| EpisodeError::io(&path, e);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let holder = holder(&mut file);
                match contention {
                    Contention::Fail => {
                        return Err(EpisodeError::Locked { dir: dir.to_path_buf(), holder })
                    }
                    Contention::Wait => {
                        eprintln!("{} is being written by {holder}; waiting for it", dir.display());
                        file.lock().map_err(io)?;
                    }
                }
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(e)),
        }
        file.set_len(0).map_err(io)?;
        file.rewind().map_err(io)?;
        writeln!(file, "pid {} {what}", std::process::id()).map_err(io)?;
        file.flush().map_err(io)?;
        Ok(Self { file, path })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        let _ = self.file.unlock();
    }
}

/// The holder's line of a locked file ("pid N command"), or a placeholder.
fn holder(file: &mut File) -> String {
    let mut text = String::new();
    let _ = file.rewind().and_then(|()| file.read_to_string(&mut text));
    match text.lines().next() {
        Some(line) if !line.is_empty() => format!("process {line}"),
        _ => "another process (it has not written its PID yet)".into(),
    }
}
