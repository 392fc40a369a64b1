//! File system helpers: atomic writes, corpus listing.

use std::fs::{self, File};
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::engine::faults::crash_point;
use crate::error::PipelineError;

/// Suffix of in-progress files; anything carrying it is garbage after a crash.
pub const TMP_MARKER: &str = ".tmp-";

/// Write `bytes` to `path` so that readers see the old file or the new one,
/// never a part: write a temporary file beside it, fsync, rename, fsync the
/// folder.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), PipelineError> {
    let dir = path.parent().unwrap_or(Path::new("."));
    fs::create_dir_all(dir).map_err(PipelineError::io(dir))?;
    let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("file");
    let tmp = dir.join(format!(".{name}{TMP_MARKER}{}", std::process::id()));
    {
        let mut f = File::create(&tmp).map_err(PipelineError::io(&tmp))?;
        f.write_all(bytes).map_err(PipelineError::io(&tmp))?;
        f.sync_all().map_err(PipelineError::io(&tmp))?;
    }
    crash_point("tmp-written");
    fs::rename(&tmp, path).map_err(PipelineError::io(path))?;
    if let Ok(d) = File::open(dir) {
        // Makes the rename durable; not all file systems support it.
        let _ = d.sync_all();
    }
    Ok(())
}

/// [`write_atomic`], skipped when the file already holds exactly `bytes`
/// (a run with nothing to do leaves the build folder untouched).
pub fn write_atomic_if_changed(path: &Path, bytes: &[u8]) -> Result<(), PipelineError> {
    if fs::read(path).is_ok_and(|old| old == bytes) {
        return Ok(());
    }
    write_atomic(path, bytes)
}

/// Remove temporary files and folders a killed run left in `dir`.
pub fn remove_tmp_files(dir: &Path) {
    let Ok(entries) = fs::read_dir(dir) else {
        return;
    };
    for e in entries.flatten() {
        if e.file_name().to_string_lossy().contains(TMP_MARKER) {
            let p = e.path();
            let _ = if p.is_dir() {
                fs::remove_dir_all(p)
            } else {
                fs::remove_file(p)
            };
        }
    }
}

/// Files under `root`, as sorted relative paths with `/` separators, at most
/// `max_depth` folders deep; hidden files and folders are skipped.
pub fn list_files(root: &Path, max_depth: usize) -> Result<Vec<String>, PipelineError> {
    fn walk(
        dir: &Path,
        rel: &str,
        depth: usize,
        max: usize,
        out: &mut Vec<String>,
    ) -> Result<(), PipelineError> {
        for e in fs::read_dir(dir).map_err(PipelineError::io(dir))? {
            let e = e.map_err(PipelineError::io(dir))?;
            let name = e.file_name().to_string_lossy().into_owned();
            if name.starts_with('.') {
                continue;
            }
            let path = e.path();
            let rel_path = if rel.is_empty() {
                name.clone()
            } else {
                format!("{rel}/{name}")
            };
            // metadata() follows symlinks, so linked corpora work.
            match fs::metadata(&path) {
                Ok(m) if m.is_dir() && depth < max => walk(&path, &rel_path, depth + 1, max, out)?,
                Ok(m) if m.is_file() => out.push(rel_path),
                _ => {}
            }
        }
        Ok(())
    }
    let mut out = Vec::new();
    walk(root, "", 0, max_depth, &mut out)?;
    out.sort();
    Ok(out)
}

/// `path` made absolute against the working folder (without resolving links).
pub fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn atomic_write_replaces_and_leaves_no_temporary() {
        let d = tempfile::tempdir().unwrap();
        let p = d.path().join("a/b.txt");
        write_atomic(&p, b"one").unwrap();
        write_atomic(&p, b"two").unwrap();
        assert_eq!(fs::read(&p).unwrap(), b"two");
        let names: Vec<_> = fs::read_dir(p.parent().unwrap())
            .unwrap()
            .flatten()
            .map(|e| e.file_name())
            .collect();
        assert_eq!(names.len(), 1);
    }

    #[test]
    fn listing_is_sorted_relative_and_skips_hidden() {
        let d = tempfile::tempdir().unwrap();
        fs::create_dir_all(d.path().join("Audio")).unwrap();
        fs::create_dir_all(d.path().join(".git")).unwrap();
        fs::write(d.path().join("Audio/b.wav"), b"").unwrap();
        fs::write(d.path().join("Audio/a.wav"), b"").unwrap();
        fs::write(d.path().join(".git/x"), b"").unwrap();
        fs::write(d.path().join("z.txt"), b"").unwrap();
        assert_eq!(
            list_files(d.path(), 3).unwrap(),
            ["Audio/a.wav", "Audio/b.wav", "z.txt"]
        );
    }
}
