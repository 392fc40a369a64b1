//! Objective evaluation of generated motion (the GENEA 2020 numerical
//! measures): joint positions from BVH, average jerk and acceleration,
//! speed histograms and their Hellinger distance, canonical correlation,
//! the Frechet Gesture Distance; the GENEA Leaderboard's weight-free
//! measures ([`leaderboard`]); the scoring of systems and its pictures.

pub mod beat_consistency;
pub mod beats;
pub mod bootstrap;
pub mod cca;
pub mod extras;
pub mod fgd;
pub mod frechet;
pub mod kinematics;
pub mod leaderboard;
pub mod mismatch;
pub mod plausibility;
pub mod plots;
pub mod positions;
pub mod score;
pub mod speech;
pub mod uncertainty;

use std::sync::Arc;

use arrow_array::{ArrayRef, Float64Array, RecordBatch, StringArray};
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
    /// The 95% bootstrap interval of an overall value (see [`uncertainty`]).
    pub interval: Option<bootstrap::Interval>,
}

impl MetricRow {
    /// A value over every sequence, without an interval yet.
    pub fn overall(
        system: &str,
        split: Option<&str>,
        metric: &str,
        value: f64,
        unit: &str,
    ) -> Self {
        Self {
            system: system.to_string(),
            split: split.map(str::to_string),
            sequence: None,
            metric: metric.to_string(),
            value,
            unit: unit.to_string(),
            interval: None,
        }
    }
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
        Arc::new(
            rows.iter()
                .map(|r| r.interval.map(|i| i.low))
                .collect::<Float64Array>(),
        ),
        Arc::new(
            rows.iter()
                .map(|r| r.interval.map(|i| i.high))
                .collect::<Float64Array>(),
        ),
    ];
    RecordBatch::try_new(METRICS.schema(), columns).expect("columns match the schema")
}

/// The `[evaluate]` params: what the pipeline's `evaluate` stage scores and how.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EvaluateParams {
    /// Joints whose positions are scored (default: the GENEA 2020 set).
    pub joints: Vec<String>,
    /// Joints whose speeds make the histogram.
    pub speed_joints: Vec<String>,
    /// Speed histogram range, cm/s (1 cm/s bins).
    pub max_speed: f64,
    /// The Hellinger distance on the 2020 script's per-bin wrist share.
    pub genea2020: bool,
    /// Splits scored.
    pub splits: Vec<String>,
    /// Seed of the mismatched control's pairing of sentences.
    pub seed: u64,
    /// Frames between the starts of the FGD's scored windows (0: half a window).
    pub fgd_stride: usize,
    /// The FGD encoder.
    pub fgd: fgd::FgdParams,
    /// Bootstrap draws of every interval (seeded by `seed`).
    pub replicates: usize,
}

impl Default for EvaluateParams {
    fn default() -> Self {
        Self {
            joints: positions::GENEA2020_JOINTS.map(String::from).to_vec(),
            speed_joints: vec!["RightHand".into(), "LeftHand".into()],
            max_speed: 59.0,
            genea2020: false,
            splits: vec!["dev".into(), "test".into()],
            seed: 1,
            fgd_stride: 0,
            fgd: fgd::FgdParams::default(),
            replicates: bootstrap::DEFAULT_REPLICATES,
        }
    }
}

impl EvaluateParams {
    pub fn score_params(&self) -> score::ScoreParams {
        score::ScoreParams {
            speed_joints: self.speed_joints.clone(),
            max_speed: self.max_speed,
            genea2020: self.genea2020,
            fgd_stride: self.fgd_stride,
        }
    }
}
