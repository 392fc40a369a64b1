//! Fitting an artifact: the stage's fit runs with a work folder for its
//! checkpoints (`<stage>/_work/<key>/`); its files are written as one
//! folder, atomically (a temporary folder, synced, renamed over the old
//! one), and listed with their blake3 in the manifest. The listing's hash is
//! the artifact's fingerprint for the stages that apply it.

use std::collections::BTreeMap;
use std::fs::{self, File};
use std::io::Write;
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use crate::engine::faults::crash_point;
use crate::engine::fsutil::{TMP_MARKER, write_atomic};
use crate::engine::hashes::blake3_hex;
use crate::engine::manifest::{FileEntry, IssueRecord, Manifest, ShardEntry};
use crate::engine::stage::{ArtifactOutput, Ctx, FitWork, PlannedShard, Stage};
use crate::error::PipelineError;

use super::shard::{failed_entry, panic_error};

/// Hash of an artifact's file listing: what downstream shards fingerprint.
pub fn listing_hash(files: &BTreeMap<String, FileEntry>) -> String {
    let mut text = String::new();
    for (name, f) in files {
        text.push_str(&format!("{name}\t{}\t{}\n", f.blake3, f.bytes));
    }
    blake3_hex(text.as_bytes())
}

/// Fit the stage's artifact for `shard` and put it in place.
pub(super) fn fit(
    ctx: &Ctx<'_>,
    stage: &dyn Stage,
    shard: &PlannedShard,
    key: &str,
    progress: crate::engine::progress::Progress,
) -> Result<ShardEntry, PipelineError> {
    let at = stage.as_ref();
    let log = &|l: &str| progress.log(l);
    let work = FitWork {
        dir: at.work_root(ctx).join(key),
        key,
        log,
        progress,
    };
    fs::create_dir_all(&work.dir).map_err(PipelineError::io(&work.dir))?;
    let result = catch_unwind(AssertUnwindSafe(|| stage.fit(ctx, shard, &work)))
        .unwrap_or_else(|p| Err(panic_error(p)));
    let out = match result {
        Ok(out) => out,
        Err(e) => return Ok(failed_entry(shard, key, &e)),
    };
    let ArtifactOutput {
        files,
        issues,
        stats,
        timings,
    } = out;
    let dir = at.output_dir(ctx);
    write_dir_atomic(&dir, &files)?;
    crash_point("shard-renamed");
    if !timings.is_empty() {
        let shown: Vec<String> = timings
            .iter()
            .map(|(k, v)| format!("{k} {v:.2} s"))
            .collect();
        log(&format!("[{}] timings: {}", stage.name(), shown.join(", ")));
        // Wall time varies between runs: beside the outputs, never in them.
        let json = serde_json::to_vec_pretty(&timings).expect("timings serialise");
        write_atomic(&at.dir(ctx).join(TIMINGS_FILE), &json)?;
    }
    let listing: BTreeMap<String, FileEntry> = files
        .iter()
        .map(|(name, bytes)| {
            let f = FileEntry {
                blake3: blake3_hex(bytes),
                bytes: bytes.len() as u64,
            };
            (name.clone(), f)
        })
        .collect();
    Ok(ShardEntry {
        key: key.to_string(),
        inputs: shard.inputs.fingerprints(),
        file: Some(at.output.name().to_string()),
        blake3: Some(listing_hash(&listing)),
        bytes: listing.values().map(|f| f.bytes).sum(),
        rows: 0,
        stats,
        issues: issues
            .iter()
            .map(|i| IssueRecord::from_issue(&shard.id, i))
            .collect(),
        labels: BTreeMap::new(),
        files: listing,
    })
}

/// Wall-clock seconds of a stage's last fit, in its folder (not deterministic).
pub const TIMINGS_FILE: &str = "_timings.json";

/// Replace folder `dir` by one holding exactly `files`, so that readers see
/// the old folder or the new one, never a part.
fn write_dir_atomic(dir: &Path, files: &BTreeMap<String, Vec<u8>>) -> Result<(), PipelineError> {
    let parent = dir.parent().unwrap_or(Path::new("."));
    let name = dir
        .file_name()
        .and_then(|n| n.to_str())
        .unwrap_or("artifact");
    let pid = std::process::id();
    let tmp = parent.join(format!(".{name}{TMP_MARKER}{pid}"));
    let old = parent.join(format!(".{name}.old{TMP_MARKER}{pid}"));
    let _ = fs::remove_dir_all(&tmp);
    fs::create_dir_all(&tmp).map_err(PipelineError::io(&tmp))?;
    for (file, bytes) in files {
        let p = tmp.join(file);
        let mut f = File::create(&p).map_err(PipelineError::io(&p))?;
        f.write_all(bytes).map_err(PipelineError::io(&p))?;
        f.sync_all().map_err(PipelineError::io(&p))?;
    }
    if let Ok(d) = File::open(&tmp) {
        let _ = d.sync_all();
    }
    crash_point("tmp-written");
    if dir.exists() {
        fs::rename(dir, &old).map_err(PipelineError::io(dir))?;
    }
    fs::rename(&tmp, dir).map_err(PipelineError::io(dir))?;
    let _ = fs::remove_dir_all(&old);
    if let Ok(d) = File::open(parent) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// Remove the work folders of keys no longer planned (their checkpoints
/// could never be resumed).
pub(super) fn remove_stale_work(root: &Path, keep: &[&str]) {
    let Ok(entries) = fs::read_dir(root) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if !keep.contains(&name.as_str()) {
            let _ = fs::remove_dir_all(e.path());
        }
    }
}

/// The artifact folder when the manifest lists no artifact (its fit failed,
/// or the stage has nothing to fit any more).
pub(super) fn remove_unlisted(dir: &Path, manifest: &Manifest) {
    if manifest.shards.values().all(|e| e.file.is_none()) {
        let _ = fs::remove_dir_all(dir);
    }
}
