//! Objective evaluation of generated motion (the GENEA 2020 numerical
//! measures): joint positions from BVH, average jerk and acceleration,
//! speed histograms and their Hellinger distance, canonical correlation.

pub mod cca;
pub mod frechet;
pub mod kinematics;
pub mod positions;

use std::sync::Arc;

use arrow::array::{ArrayRef, Float64Array, RecordBatch, StringArray};
use gesture_schemas::METRICS;

/// One row of the `metrics` table.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricRow {
    pub system: String,
    /// dev | test in the pipeline; None for folders scored by `gesture evaluate`.
    pub split: Option<String>,
    /// The sequence (file stem); None for a value over every sequence.
    pub sequence: Option<String>,
    pub metric: String,
    pub value: f64,
    pub unit: String,
}

/// `rows` as a `metrics` batch.
pub fn metrics_table(rows: &[MetricRow]) -> RecordBatch {
    let s = |f: fn(&MetricRow) -> Option<&str>| -> ArrayRef {
        Arc::new(rows.iter().map(f).collect::<StringArray>())
    };
    let columns: Vec<ArrayRef> = vec![
        s(|r| Some(r.system.as_str())),
        s(|r| r.split.as_deref()),
        s(|r| r.sequence.as_deref()),
        s(|r| Some(r.metric.as_str())),
        Arc::new(Float64Array::from_iter_values(rows.iter().map(|r| r.value))),
        s(|r| Some(r.unit.as_str())),
    ];
    RecordBatch::try_new(METRICS.schema(), columns).expect("columns match the schema")
}
