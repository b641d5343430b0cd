//! Atomic file output, the one helper every writer of the Rust code goes through: the bytes go
//! to a hidden sibling in the same directory, are synced, and the sibling is renamed over the
//! target. A reader never sees a partial file; a failed write leaves the previous file intact
//! and removes the sibling. The sibling's name carries the writer's PID, so processes writing
//! the same file at once (array tasks of one grid) never share a temporary file: the last
//! rename wins with a complete file. A directory that must change as a whole (a run's exported
//! results) is rebuilt beside itself and swapped in ([`replace_dir_with`]).

use crate::EpisodeError;
use std::io::Write;
use std::path::{Path, PathBuf};

/// The hidden sibling `dir/.<name>.tmp-<pid>[.<ext>]` a write of `path` goes through; the
/// target's extension is repeated at the end, for writers (libtorch) that pick the format from
/// it.
pub fn temp_sibling(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let ext = path.extension().map(|e| format!(".{}", e.to_string_lossy())).unwrap_or_default();
    path.with_file_name(format!(".{name}.tmp-{}{ext}", std::process::id()))
}

/// Whether `name` is a [`temp_sibling`]'s file name (`.<name>.tmp-<pid>[.<ext>]`).
pub fn is_temp_sibling(name: &str) -> bool {
    name.starts_with('.')
        && name.split(".tmp-").nth(1).is_some_and(|rest| {
            rest.split('.')
                .next()
                .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        })
}

/// Removes the temporary files that writers killed in the middle of a write left in `dir`
/// (not recursive); call it only while holding the directory's lock
/// ([`crate::lock::DirLock`]), so that no live writer owns them. Returns how many it removed.
pub fn remove_stale_temps(dir: &Path) -> Result<usize, EpisodeError> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Ok(0) };
    let mut removed = 0;
    for entry in entries {
        let entry = entry.map_err(|e| EpisodeError::io(dir, e))?;
        if entry.file_name().to_str().is_some_and(is_temp_sibling) {
            std::fs::remove_file(entry.path()).map_err(|e| EpisodeError::io(&entry.path(), e))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Writes `path` atomically with `write`, which receives the temporary path and must create
/// the file there. Parent directories are created. On success the temporary file is synced to
/// disk and renamed over `path`; on failure it is removed and the error returned.
pub fn write_atomic_with<E: From<EpisodeError>>(
    path: &Path,
    write: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| EpisodeError::io(dir, e))?;
    }
    let tmp = temp_sibling(path);
    let result = write(&tmp).and_then(|()| {
        let sync = std::fs::File::open(&tmp).and_then(|f| f.sync_all());
        sync.map_err(|e| EpisodeError::io(path, e))?;
        std::fs::rename(&tmp, path).map_err(|e| E::from(EpisodeError::io(path, e)))
    });
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result
}

/// Writes `bytes` to `path` atomically (see [`write_atomic_with`]).
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), EpisodeError> {
    write_atomic_with(path, |tmp| {
        let mut file = std::fs::File::create(tmp).map_err(|e| EpisodeError::io(path, e))?;
        file.write_all(bytes).map_err(|e| EpisodeError::io(path, e))
    })
}

/// Replaces the directory `dir` as a whole: `fill` builds the new contents in a hidden sibling
/// (its [`temp_sibling`]), which then takes `dir`'s place, and the old directory is removed. A
/// reader never sees old and new files mixed; a failed `fill` leaves `dir` as it was. Between
/// the two renames of the swap, `dir` is briefly absent (its old contents sit in
/// `.<name>.old-<pid>`).
pub fn replace_dir_with<E: From<EpisodeError>>(
    dir: &Path,
    fill: impl FnOnce(&Path) -> Result<(), E>,
) -> Result<(), E> {
    let name = dir.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let staging = temp_sibling(dir);
    let old = dir.with_file_name(format!(".{name}.old-{}", std::process::id()));
    let clear = |p: &Path| match std::fs::remove_dir_all(p) {
        Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(EpisodeError::io(p, e)),
        _ => Ok(()),
    };
    clear(&staging)?;
    std::fs::create_dir_all(&staging).map_err(|e| EpisodeError::io(&staging, e))?;
    if let Err(e) = fill(&staging) {
        let _ = std::fs::remove_dir_all(&staging);
        return Err(e);
    }
    clear(&old)?;
    let had_old = dir.exists();
    if had_old {
        std::fs::rename(dir, &old).map_err(|e| EpisodeError::io(dir, e))?;
    }
    if let Err(e) = std::fs::rename(&staging, dir) {
        if had_old {
            let _ = std::fs::rename(&old, dir);
        }
        return Err(EpisodeError::io(dir, e).into());
    }
    Ok(clear(&old)?)
}
