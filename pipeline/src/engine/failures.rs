//! The `_failures` table of a stage.

use std::path::Path;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::{ArrayRef, StringArray};
use gesture_schemas::{
    FAILURES, FORMAT_VERSION, META_FORMAT_VERSION, META_SCHEMA_VERSION, META_STAGE, META_TABLE,
};

use crate::engine::fsutil::write_atomic_if_changed;
use crate::engine::manifest::IssueRecord;
use crate::engine::parquet_io;
use crate::error::PipelineError;

pub fn failures_batch(stage: &str, issues: &[IssueRecord]) -> RecordBatch {
    let col = |f: &dyn Fn(&IssueRecord) -> Option<String>| -> ArrayRef {
        Arc::new(StringArray::from(issues.iter().map(f).collect::<Vec<_>>()))
    };
    let columns = vec![
        col(&|_| Some(stage.to_string())),
        col(&|i| Some(i.shard.clone())),
        col(&|i| i.item.clone()),
        col(&|i| Some(i.severity.clone())),
        col(&|i| i.file.clone()),
        col(&|i| i.location.clone()),
        col(&|i| Some(i.message.clone())),
    ];
    RecordBatch::try_new(FAILURES.schema(), columns).expect("failures schema matches")
}

/// Write the stage's failures table (also when empty, so readers always find it).
pub fn write_failures(
    path: &Path,
    stage: &str,
    issues: &[IssueRecord],
) -> Result<(), PipelineError> {
    let meta = [
        (META_TABLE, FAILURES.name.to_string()),
        (META_SCHEMA_VERSION, FAILURES.version.to_string()),
        (META_FORMAT_VERSION, FORMAT_VERSION.to_string()),
        (META_STAGE, stage.to_string()),
    ];
    let bytes = parquet_io::encode(&failures_batch(stage, issues), &meta).map_err(|m| {
        PipelineError::Parquet {
            path: path.to_path_buf(),
            message: m,
        }
    })?;
    write_atomic_if_changed(path, &bytes)
}
