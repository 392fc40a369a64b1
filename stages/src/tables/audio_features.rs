//! Stage `audio_features`: sentences + a recording's audio -> table
//! `audio_features`; and `audio_stats` over the training split.
//!
//! The recording's audio is analysed once at 100 fps (`audio` module); each
//! sentence then takes its frames `frame_start .. frame_start + frame_count`
//! of the shared grid, so its rows line up with `motion` and `text_features`.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::{
    Array, ArrayRef, Float32Array, Float64Array, Int32Array, ListArray, StringArray,
};
use arrow_buffer::OffsetBuffer;
use arrow_schema::{DataType, Field};
use gesture_schemas::{AUDIO_FEATURES, AUDIO_STATS};

use crate::tables::segment::sentence_frames;
use gesture_core::columns::{MeanStd, float_list, stats_batch};
use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;
use gesture_signal::audio::{AudioParams, Frame, Frames100, features_100};

/// Version of the audio feature code; bump when its output changes for the same input.
pub const VERSION: u32 = 1;

#[derive(Default)]
struct Rows {
    recording: Vec<String>,
    sentence: Vec<String>,
    frame: Vec<i32>,
    time: Vec<f64>,
    mfcc: Vec<f32>,
    log_f0: Vec<f32>,
    energy: Vec<f32>,
    delta_log_f0: Vec<f32>,
    delta_energy: Vec<f32>,
    voiced: Vec<f32>,
}

impl Rows {
    fn push(&mut self, rec: &str, id: &str, frame: i32, t: f64, f: Frame) {
        self.recording.push(rec.to_string());
        self.sentence.push(id.to_string());
        self.frame.push(frame);
        self.time.push(t);
        self.mfcc.extend(f.mfcc);
        self.log_f0.push(f.log_f0);
        self.energy.push(f.energy);
        self.delta_log_f0.push(f.delta_log_f0);
        self.delta_energy.push(f.delta_energy);
        self.voiced.push(f.voiced);
    }

    fn finish(self, numcep: usize) -> Result<RecordBatch, InputError> {
        let n = self.frame.len();
        let schema = AUDIO_FEATURES.schema();
        let item = match schema
            .field_with_name("mfcc")
            .map(|f| f.data_type().clone())
        {
            Ok(DataType::List(f)) => f,
            _ => Arc::new(Field::new("item", DataType::Float32, true)),
        };
        let mfcc = ListArray::new(
            item,
            OffsetBuffer::from_lengths(std::iter::repeat_n(numcep, n)),
            Arc::new(Float32Array::from(self.mfcc)),
            None,
        );
        let columns: Vec<ArrayRef> = vec![
            Arc::new(StringArray::from(self.recording)),
            Arc::new(StringArray::from(self.sentence)),
            Arc::new(Int32Array::from(self.frame)),
            Arc::new(Float64Array::from(self.time)),
            Arc::new(mfcc),
            Arc::new(Float32Array::from(self.log_f0)),
            Arc::new(Float32Array::from(self.energy)),
            Arc::new(Float32Array::from(self.delta_log_f0)),
            Arc::new(Float32Array::from(self.delta_energy)),
            Arc::new(Float32Array::from(self.voiced)),
        ];
        RecordBatch::try_new(schema, columns)
            .map_err(|e| InputError::new(format!("internal: audio_features batch: {e}")))
    }
}

/// The frames of every sentence of one recording, from its mono samples.
pub fn audio_table(
    sentences: &RecordBatch,
    samples: &[f32],
    rate: u32,
    p: &AudioParams,
) -> Result<ShardOutput, InputError> {
    let sentences = sentence_frames(sentences)?;
    let feats = features_100(samples, rate, p)?;
    let mut rows = Rows::default();
    let mut issues = Vec::new();
    let mut stats = BTreeMap::new();
    for s in &sentences {
        let id = s.sentence_id.as_str();
        let Some((first, count)) = s.frames else {
            issues.push(Issue::dropped(
                id,
                InputError::new("sentence has no times, so no audio frames"),
            ));
            continue;
        };
        let f = s.fps;
        if (100.0 / f).fract().abs() > 1e-9 {
            return Err(InputError::at(
                "segment.fps",
                format!("{f} fps does not divide the 100 fps analysis rate"),
            ));
        }
        let first = first.max(0) as usize;
        let count = count.max(0) as usize;
        for k in 0..count {
            rows.push(
                &s.recording_id,
                id,
                k as i32,
                (first + k) as f64 / f,
                feats.grid_frame(first + k, f),
            );
        }
        *stats.entry("frames".into()).or_insert(0.0) += count as f64;
        *stats.entry("sentences".into()).or_insert(0.0) += 1.0;
    }
    *stats.entry("voiced_100fps".into()).or_insert(0.0) +=
        feats.voiced.iter().filter(|&&v| v).count() as f64;
    *stats.entry("frames_100fps".into()).or_insert(0.0) += feats.len() as f64;
    Ok(ShardOutput::new(rows.finish(p.numcep)?, issues, stats))
}

/// A whole file's features as one "sentence" named `id`: every 100 fps frame
/// (`fps` = 100) or every grid frame up to the end of the audio (`fps` = 20).
pub fn file_table(id: &str, feats: &Frames100, fps: f64) -> Result<RecordBatch, InputError> {
    let mut rows = Rows::default();
    let per = (100.0 / fps).round().max(1.0) as usize;
    let n = feats.len().div_ceil(per);
    for k in 0..n {
        let frame = if per == 1 {
            feats.frame(k)
        } else {
            feats.grid_frame(k, fps)
        };
        rows.push(id, id, k as i32, k as f64 / fps, frame);
    }
    rows.finish(feats.numcep)
}

pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    let voiced = if get("frames_100fps") > 0.0 {
        100.0 * get("voiced_100fps") / get("frames_100fps")
    } else {
        0.0
    };
    format!(
        "{} sentences, {} frames of audio features; {voiced:.0}% of 10 ms frames voiced",
        get("sentences"),
        get("frames")
    )
}

/// Per-dimension mean and population std of every feature column over `tables`.
pub fn audio_stats(tables: &[RecordBatch]) -> Result<ShardOutput, InputError> {
    let scalars = ["log_f0", "energy", "delta_log_f0", "delta_energy", "voiced"];
    let mut acc: Option<MeanStd> = None;
    for t in tables {
        let (mfcc, dims) = float_list(t, "mfcc", "audio_features.mfcc")?;
        if mfcc.is_empty() {
            continue;
        }
        let acc = acc.get_or_insert_with(|| MeanStd::new(dims + scalars.len()));
        if acc.dims() != dims + scalars.len() {
            return Err(InputError::at(
                "audio_features.mfcc",
                "shards disagree on the number of MFCCs",
            ));
        }
        let cols: Vec<Float32Array> = scalars
            .iter()
            .map(|s| {
                t.column_by_name(s)
                    .and_then(|c| c.as_any().downcast_ref::<Float32Array>().cloned())
            })
            .collect::<Option<_>>()
            .ok_or_else(|| InputError::at("audio_features", "missing a feature column"))?;
        for (r, row) in mfcc.chunks_exact(dims).enumerate() {
            acc.add(
                row.iter()
                    .map(|&v| f64::from(v))
                    .chain(cols.iter().map(|c| f64::from(c.value(r)))),
            );
        }
    }
    let acc = acc.unwrap_or_else(|| MeanStd::new(0));
    let dims = acc.dims().saturating_sub(scalars.len());
    let batch = stats_batch(AUDIO_STATS.schema(), &acc, |d| {
        if d < dims {
            ("mfcc".to_string(), d as i32)
        } else {
            (scalars[d - dims].to_string(), 0)
        }
    })?;
    let n = acc.finish().2;
    let mut stats = BTreeMap::new();
    stats.insert("frames".to_string(), n as f64);
    Ok(ShardOutput::new(batch, Vec::new(), stats))
}
