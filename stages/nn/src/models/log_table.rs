//! The `training_log` table of one training run.

use std::sync::Arc;

use arrow_array::{ArrayRef, BooleanArray, Float64Array, Int32Array, RecordBatch, StringArray};
use gesture_schemas::TRAINING_LOG;

use super::train::LogRow;

/// `rows` of model `model` (dae | blstm) as a `training_log` batch.
pub fn log_table(model: &str, rows: &[LogRow]) -> RecordBatch {
    let columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(vec![model; rows.len()])),
        Arc::new(StringArray::from_iter_values(
            rows.iter().map(|r| r.phase.as_str()),
        )),
        Arc::new(Int32Array::from_iter_values(
            rows.iter().map(|r| r.epoch as i32),
        )),
        Arc::new(Float64Array::from_iter_values(
            rows.iter().map(|r| r.train_loss),
        )),
        Arc::new(Float64Array::from_iter(rows.iter().map(|r| r.val_loss))),
        Arc::new(Float64Array::from_iter_values(
            rows.iter().map(|r| r.learning_rate),
        )),
        Arc::new(BooleanArray::from_iter(rows.iter().map(|r| Some(r.best)))),
    ];
    RecordBatch::try_new(TRAINING_LOG.schema(), columns).expect("columns match the schema")
}
