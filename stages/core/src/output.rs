//! What a stage returns for one shard.
//!
//! Shared vocabulary of the stages; knows no table schema and no file.

use std::collections::BTreeMap;

use arrow_array::RecordBatch;

use crate::error::Issue;

/// One shard's output table, the issues found while making it, and summary
/// numbers the runner adds up over shards (e.g. `sentences`, `duration_s`).
#[derive(Debug, Clone)]
pub struct ShardOutput {
    pub batch: RecordBatch,
    pub issues: Vec<Issue>,
    pub stats: BTreeMap<String, f64>,
    /// Extra Parquet key-value metadata for the shard file (e.g. `gesture.joints`).
    pub metadata: BTreeMap<String, String>,
}

impl ShardOutput {
    pub fn new(batch: RecordBatch, issues: Vec<Issue>, stats: BTreeMap<String, f64>) -> Self {
        Self {
            batch,
            issues,
            stats,
            metadata: BTreeMap::new(),
        }
    }
}
