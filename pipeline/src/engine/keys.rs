//! Shard keys: what must match for a stored shard or artifact to be
//! reused. The runner writes them; `gesture status` recomputes them to say
//! what a run would do.

use std::collections::BTreeMap;
use std::fs;
use std::path::Path;

use crate::engine::hashes::blake3_hex;
use crate::engine::manifest::ShardEntry;
use crate::engine::stage::{Output, Stage};

/// Params hash: blake3 of the canonical JSON of the params.
pub fn params_hash(params: &serde_json::Value) -> String {
    blake3_hex(&serde_json::to_vec(params).expect("params serialise"))
}

/// A shard's key: what must match for a stored shard to be reused.
pub fn shard_key(
    stage: &dyn Stage,
    params_hash: &str,
    inputs: &BTreeMap<String, String>,
) -> String {
    let key = serde_json::json!({
        "stage": stage.name(),
        "version": stage.version(),
        "params": params_hash,
        "inputs": inputs,
    });
    blake3_hex(&serde_json::to_vec(&key).expect("key serialises"))
}

/// Whether a stored shard can be kept: same key, and its output still there.
pub fn reusable(entry: &ShardEntry, key: &str, output_dir: &Path, output: Output) -> bool {
    entry.key == key
        && match (&entry.file, output) {
            (None, _) => true,
            (Some(f), Output::Table(_)) => {
                std::fs::metadata(output_dir.join(f)).is_ok_and(|m| m.len() == entry.bytes)
            }
            (Some(_), Output::Artifact(_)) => artifact_ok(entry, output_dir),
        }
}

/// Whether every file a stored artifact entry lists is in place, at its size.
pub fn artifact_ok(entry: &ShardEntry, dir: &Path) -> bool {
    !entry.files.is_empty()
        && entry
            .files
            .iter()
            .all(|(name, f)| fs::metadata(dir.join(name)).is_ok_and(|m| m.len() == f.bytes))
}
