//! Making one table shard: run the stage, write the Parquet file atomically,
//! and describe it for the manifest.

use std::collections::{BTreeMap, BTreeSet};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::Path;

use gesture_core::InputError;
use gesture_core::Severity;
use gesture_core::ShardOutput;
use gesture_schemas::{
    FORMAT_VERSION, META_FORMAT_VERSION, META_PARAMS_HASH, META_SCHEMA_VERSION, META_STAGE,
    META_STAGE_VERSION, META_TABLE,
};

use crate::engine::faults::crash_point;
use crate::engine::fsutil::write_atomic;
use crate::engine::hashes::blake3_hex;
use crate::engine::manifest::{IssueRecord, Manifest, ShardEntry};
use crate::engine::parquet_io;
use crate::engine::stage::{Ctx, PlannedShard, Stage};
use crate::error::PipelineError;

/// The message of a caught panic, as an input error (a panic is a bug).
pub(super) fn panic_error(panic: Box<dyn std::any::Any + Send>) -> InputError {
    let msg = panic
        .downcast_ref::<String>()
        .cloned()
        .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
        .unwrap_or_default();
    InputError::new(format!("internal error (please report): {msg}"))
}

/// The manifest entry of a shard that failed with `e`.
pub(super) fn failed_entry(shard: &PlannedShard, key: &str, e: &InputError) -> ShardEntry {
    ShardEntry {
        key: key.to_string(),
        inputs: shard.inputs.fingerprints(),
        file: None,
        blake3: None,
        bytes: 0,
        rows: 0,
        stats: BTreeMap::new(),
        issues: vec![IssueRecord::new(&shard.id, Severity::Error, None, e)],
        labels: BTreeMap::new(),
        files: BTreeMap::new(),
    }
}

/// Make one shard: run the stage, write the file, return its manifest entry.
/// Input problems (and panics, which would be bugs) become a failed entry.
pub(super) fn make_shard(
    ctx: &Ctx<'_>,
    stage: &dyn Stage,
    shard: &PlannedShard,
    key: &str,
    phash: &str,
    table_dir: &Path,
) -> Result<ShardEntry, PipelineError> {
    let result = catch_unwind(AssertUnwindSafe(|| stage.run(ctx, shard)))
        .unwrap_or_else(|p| Err(panic_error(p)));
    let file = format!("{}.parquet", shard.id);
    let path = table_dir.join(&file);
    let failed = |e: InputError| {
        // A shard that used to succeed must not leave its old file behind.
        let _ = std::fs::remove_file(&path);
        failed_entry(shard, key, &e)
    };
    let out = match result {
        Ok(out) => out,
        Err(e) => return Ok(failed(e)),
    };
    let labels = stage.labels(&out);
    let ShardOutput {
        batch,
        issues,
        stats,
        metadata,
    } = out;
    let mut meta = vec![
        (META_TABLE, stage.output().name().to_string()),
        (META_SCHEMA_VERSION, stage.output().version().to_string()),
        (META_FORMAT_VERSION, FORMAT_VERSION.to_string()),
        (META_STAGE, stage.name().to_string()),
        (META_STAGE_VERSION, stage.version().to_string()),
        (META_PARAMS_HASH, phash.to_string()),
    ];
    meta.extend(metadata.iter().map(|(k, v)| (k.as_str(), v.clone())));
    let bytes = match parquet_io::encode(&batch, &meta) {
        Ok(b) => b,
        Err(e) => {
            return Ok(failed(InputError::new(format!(
                "internal: cannot encode Parquet: {e}"
            ))));
        }
    };
    write_atomic(&path, &bytes)?;
    crash_point("shard-renamed");
    Ok(ShardEntry {
        key: key.to_string(),
        inputs: shard.inputs.fingerprints(),
        file: Some(file),
        blake3: Some(blake3_hex(&bytes)),
        bytes: bytes.len() as u64,
        rows: batch.num_rows() as u64,
        stats,
        issues: issues
            .iter()
            .map(|i| IssueRecord::from_issue(&shard.id, i))
            .collect(),
        labels,
        files: BTreeMap::new(),
    })
}

/// Shard files the manifest does not list: left by a run killed between a
/// rename and its manifest checkpoint, or by shards that disappeared.
pub(super) fn remove_unlisted_shards(table_dir: &Path, manifest: &Manifest) {
    let listed: BTreeSet<&str> = manifest
        .shards
        .values()
        .filter_map(|e| e.file.as_deref())
        .collect();
    let Ok(entries) = std::fs::read_dir(table_dir) else {
        return;
    };
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.ends_with(".parquet") && !listed.contains(name.as_str()) {
            let _ = std::fs::remove_file(e.path());
        }
    }
}
