//! `_manifest.json`: the runner's record of how each shard of a table was made.
//!
//! It is rewritten atomically after every finished shard, so a killed run
//! resumes where it stopped. Its content is a pure function of inputs,
//! params and code (sorted maps, no times or host names), so two builds of
//! the same corpus have identical manifests.

use std::collections::BTreeMap;
use std::path::Path;

use gesture_core::InputError;
use gesture_core::Issue;
use gesture_core::Severity;
use serde::{Deserialize, Serialize};

use crate::error::PipelineError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format_version: u32,
    pub table: String,
    pub schema_version: u32,
    pub stage: String,
    pub stage_version: u32,
    pub params_hash: String,
    /// The stage's params as run, for `gesture status` to say what changed.
    pub params: serde_json::Value,
    pub shards: BTreeMap<String, ShardEntry>,
    /// Problems found while planning (files that belong to no recording).
    #[serde(default)]
    pub warnings: Vec<IssueRecord>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ShardEntry {
    /// blake3 over stage, version, params hash and `inputs`.
    pub key: String,
    /// What the shard was made from: input name -> fingerprint.
    pub inputs: BTreeMap<String, String>,
    /// The Parquet file, relative to the table folder; None when the shard failed.
    pub file: Option<String>,
    /// blake3 of the Parquet file: what downstream shards fingerprint.
    pub blake3: Option<String>,
    pub bytes: u64,
    pub rows: u64,
    #[serde(default)]
    pub stats: BTreeMap<String, f64>,
    #[serde(default)]
    pub issues: Vec<IssueRecord>,
    /// Facts downstream planners read without opening the shard (ingest:
    /// the recording's `split`).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub labels: BTreeMap<String, String>,
    /// An artifact's files (relative to its folder) with their blake3 and
    /// size; `blake3` above is then the hash of this listing.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub files: BTreeMap<String, FileEntry>,
}

#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileEntry {
    pub blake3: String,
    pub bytes: u64,
}

impl ShardEntry {
    pub fn failed(&self) -> bool {
        self.file.is_none()
    }
}

/// An [`Issue`] as stored: one row of the `failures` table.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct IssueRecord {
    pub shard: String,
    pub severity: String,
    pub item: Option<String>,
    pub file: Option<String>,
    pub location: Option<String>,
    pub message: String,
}

impl IssueRecord {
    pub fn new(shard: &str, severity: Severity, item: Option<String>, e: &InputError) -> Self {
        Self {
            shard: shard.to_string(),
            severity: severity.as_str().to_string(),
            item,
            file: e.file.clone(),
            location: e.location.clone(),
            message: e.to_string(),
        }
    }

    pub fn from_issue(shard: &str, i: &Issue) -> Self {
        Self::new(shard, i.severity, i.item.clone(), &i.error)
    }

    pub fn is_error(&self) -> bool {
        self.severity == Severity::Error.as_str()
    }
}

impl Manifest {
    /// Read a manifest; `Ok(None)` when there is none yet.
    pub fn load(path: &Path) -> Result<Option<Self>, PipelineError> {
        match std::fs::read(path) {
            Ok(b) => serde_json::from_slice(&b)
                .map(Some)
                .map_err(|e| PipelineError::Manifest {
                    path: path.to_path_buf(),
                    message: e.to_string(),
                }),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(PipelineError::Io {
                path: path.to_path_buf(),
                source: e,
            }),
        }
    }

    pub fn to_json(&self) -> Vec<u8> {
        let mut v = serde_json::to_vec_pretty(self).expect("manifest serialises");
        v.push(b'\n');
        v
    }

    /// Every issue: planning warnings, then each shard's, by shard id.
    pub fn all_issues(&self) -> Vec<IssueRecord> {
        let mut v = self.warnings.clone();
        for s in self.shards.values() {
            v.extend(s.issues.iter().cloned());
        }
        v
    }
}
