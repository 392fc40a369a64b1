//! The `predictions` table: one recording's frames through the fitted
//! gesture models (the full one and each ablation), each predicted code
//! decoded by the DAE and Savitzky-Golay smoothed along its sentence.
//!
//! Owns [`SmoothingParams`], [`Draw`] and [`predictions_table`]; the windows and the
//! network are [`super::task`]'s, the decoder [`crate::dae::model`]'s.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::{Array, ArrayRef, Float64Array, Int32Array, RecordBatch, StringArray};
use gesture_schemas::PREDICTIONS;
use serde::{Deserialize, Serialize};

use super::GestureModel;
use super::inputs::recording_rows;
use super::windows::Sequences;
use crate::dae::model::DaeModel;
use gesture_core::columns::{float_list_column, frame_keys};
use gesture_core::error::InputError;
use gesture_core::output::ShardOutput;
use gesture_signal::savgol::savgol;
use gesture_text::layout::Group;
use gesture_text::vector::Vectoriser;

/// Code version of the predict stage; bump when its output changes.
pub const VERSION: u32 = 2;

/// The `[smoothing]` params: Savitzky-Golay on the decoded exp maps, per
/// sentence at the frame grid's rate (the paper smooths but gives no window).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SmoothingParams {
    /// Window in frames, odd; 0 or 1: no smoothing.
    pub window: usize,
    /// Polynomial order, below the window.
    pub order: usize,
}

impl Default for SmoothingParams {
    fn default() -> Self {
        Self {
            window: 0,
            order: 3,
        }
    }
}

impl SmoothingParams {
    pub fn check(&self) -> Result<(), InputError> {
        if self.window > 1 && (self.window.is_multiple_of(2) || self.order >= self.window) {
            return Err(InputError::at(
                "smoothing",
                format!(
                    "window must be odd and above the order, got window {} order {}",
                    self.window, self.order
                ),
            ));
        }
        Ok(())
    }
}

/// A fitted model as prediction uses it, whatever its family (the
/// gesture network, an ablation, a baseline): each frame's input row to
/// that frame's DAE code.
pub trait CodePredictor: Send + Sync {
    /// The input groups it reads (its vectoriser's).
    fn inputs(&self) -> &[Group];
    /// Code values per frame.
    fn code_width(&self) -> usize;
    /// One code per row of `x`, row-major, in code units (a generative
    /// model's sample 1 under its own seed).
    fn predict_codes(&self, x: &Sequences) -> Result<Vec<f32>, InputError>;
    /// Sample `draw.sample` (1-based) under `draw.seed` (None: the
    /// model's own) of a generative model; a deterministic model has one
    /// answer and gives it.
    fn sample_codes(&self, x: &Sequences, _draw: &Draw) -> Result<Vec<f32>, InputError> {
        self.predict_codes(x)
    }
    /// Whether samples differ by seed (`gesture synthesize --samples`).
    fn is_sampled(&self) -> bool {
        false
    }
}

impl CodePredictor for GestureModel {
    fn inputs(&self) -> &[Group] {
        &self.inputs
    }

    fn code_width(&self) -> usize {
        self.config.output
    }

    fn predict_codes(&self, x: &Sequences) -> Result<Vec<f32>, InputError> {
        self.predict(x)
    }
}

/// Which sample a generative model gives: the pipeline's predictions are
/// sample 1 under each model's own seed; `gesture synthesize --samples K
/// --seed S` asks for others. Deterministic models ignore it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Draw {
    /// The sampling seed; None: the model's own (its training seed).
    pub seed: Option<u64>,
    /// 1-based sample number under that seed.
    pub sample: u64,
    /// Integration steps from noise (`[flow] steps`).
    pub steps: usize,
    /// Classifier-free guidance weight (`[flow] guidance`; 1: none).
    pub guidance: f64,
}

impl Default for Draw {
    fn default() -> Self {
        Self {
            seed: None,
            sample: 1,
            steps: 20,
            guidance: 1.0,
        }
    }
}

/// The system name of sample `k` (2 and up) of generative model `name`
/// in the predictions (sample 1 is `name` itself).
pub fn sample_system(name: &str, k: u64) -> String {
    format!("{name}_s{k}")
}

/// One fitted model, the vectoriser of its input groups and the sample it gives.
pub struct Predictor<'a> {
    /// The model's name in the table's `model` column (`model`,
    /// `model_audio_only`, ..., `flow_s2` for a generative model's second sample).
    pub name: &'a str,
    pub model: &'a dyn CodePredictor,
    pub vectoriser: &'a Vectoriser,
    pub draw: Draw,
}

/// Smooth every dimension of one sentence's rows (`width` per frame) in place.
fn smooth(rows: &mut [f32], width: usize, p: &SmoothingParams) -> Result<(), InputError> {
    if p.window <= 1 || width == 0 {
        return Ok(());
    }
    let frames = rows.len() / width;
    for d in 0..width {
        let series: Vec<f64> = (0..frames)
            .map(|f| f64::from(rows[f * width + d]))
            .collect();
        let s = savgol(&series, p.window, p.order)
            .map_err(|e| InputError::at("smoothing", e.to_string()))?;
        for (f, v) in s.into_iter().enumerate() {
            rows[f * width + d] = v as f32;
        }
    }
    Ok(())
}

/// Every frame of one recording (`text`: its text_features shard, `audio`:
/// its audio_features shard) through each of `models`, decoded by `dae`.
pub fn predictions_table(
    text: &RecordBatch,
    audio: &RecordBatch,
    models: &[Predictor<'_>],
    dae: &DaeModel,
    smoothing: &SmoothingParams,
) -> Result<ShardOutput, InputError> {
    smoothing.check()?;
    let (sid, frame) = frame_keys(text, "text_features")?;
    let time = text
        .column_by_name("time_s")
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| InputError::at("text_features.time_s", "missing, or not Float64"))?;
    let recording = text
        .column_by_name("recording_id")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| InputError::at("text_features.recording_id", "missing column"))?;
    let expmap_width = dae.config.input;
    let code_width = dae.config.code;
    let (mut names, mut rec, mut sent, mut frames, mut times) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let (mut codes, mut expmaps) = (Vec::new(), Vec::new());
    let mut stats = BTreeMap::new();
    for p in models {
        if p.model.code_width() != code_width {
            return Err(InputError::new(format!(
                "model {} predicts {} code values, the DAE decodes {code_width}",
                p.name,
                p.model.code_width()
            )));
        }
        let rows = recording_rows(p.vectoriser, text, audio, None)?;
        let predicted = p
            .model
            .sample_codes(&rows.inputs, &p.draw)
            .map_err(|e| InputError::new(format!("model {}: {e}", p.name)))?;
        let mut decoded = dae.decode(&predicted, code_width)?;
        for s in &rows.inputs.sentences {
            smooth(
                &mut decoded[s.start * expmap_width..s.end * expmap_width],
                expmap_width,
                smoothing,
            )?;
        }
        // recording_rows keeps the text table's row order, sentence by sentence.
        for r in 0..text.num_rows() {
            names.push(p.name.to_string());
            rec.push(recording.value(r).to_string());
            sent.push(sid.value(r).to_string());
            frames.push(frame.value(r));
            times.push(time.value(r));
        }
        codes.extend(predicted);
        expmaps.extend(decoded);
        stats.insert(format!("frames_{}", p.name), text.num_rows() as f64);
    }
    let schema = PREDICTIONS.schema();
    let columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(rec)),
        Arc::new(StringArray::from(names)),
        Arc::new(StringArray::from(sent)),
        Arc::new(Int32Array::from(frames)),
        Arc::new(Float64Array::from(times)),
        Arc::new(float_list_column(&schema, "code", codes, code_width)),
        Arc::new(float_list_column(&schema, "expmap", expmaps, expmap_width)),
    ];
    let batch = RecordBatch::try_new(schema, columns)
        .map_err(|e| InputError::new(format!("internal: predictions batch: {e}")))?;
    let mut out = ShardOutput::new(batch, Vec::new(), stats);
    out.metadata.insert(
        crate::dae::codes::CODE_WIDTH_KEY.to_string(),
        code_width.to_string(),
    );
    out.metadata.insert(
        gesture_motion::motion::JOINTS_KEY.to_string(),
        dae.joints.join(","),
    );
    Ok(out)
}

/// The stage's summary line.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let parts: Vec<String> = stats
        .iter()
        .filter_map(|(k, v)| k.strip_prefix("frames_").map(|m| format!("{m} {v}")))
        .collect();
    format!("frames predicted: {}", parts.join(", "))
}

/// One model's prediction of one sentence, read back from a predictions shard.
#[derive(Debug, Clone, PartialEq)]
pub struct PredictedSentence {
    pub id: String,
    /// Time of the sentence's first frame from the recording's start, s.
    pub start_s: f64,
    /// Codes, frames x code width.
    pub code: Vec<f32>,
    /// Smoothed exp maps, frames x 3 per joint, rad.
    pub expmap: Vec<f64>,
}

/// The sentences of `model` in a predictions shard, in table order.
pub fn model_sentences(
    batch: &RecordBatch,
    model: &str,
) -> Result<Vec<PredictedSentence>, InputError> {
    let text = |name: &str| {
        batch
            .column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<StringArray>())
            .ok_or_else(|| InputError::at(format!("predictions.{name}"), "missing column"))
    };
    let (models, ids) = (text("model")?, text("sentence_id")?);
    let time = batch
        .column_by_name("time_s")
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| InputError::at("predictions.time_s", "missing, or not Float64"))?;
    let (code, cw) = gesture_core::columns::float_list(batch, "code", "predictions.code")?;
    let (expmap, ew) = gesture_core::columns::float_list(batch, "expmap", "predictions.expmap")?;
    let mut out: Vec<PredictedSentence> = Vec::new();
    for r in 0..batch.num_rows() {
        if models.value(r) != model {
            continue;
        }
        let (c, e) = (&code[r * cw..(r + 1) * cw], &expmap[r * ew..(r + 1) * ew]);
        match out.last_mut() {
            Some(s) if s.id == ids.value(r) => {
                s.code.extend_from_slice(c);
                s.expmap.extend(e.iter().map(|&v| f64::from(v)));
            }
            _ => out.push(PredictedSentence {
                id: ids.value(r).to_string(),
                start_s: time.value(r),
                code: c.to_vec(),
                expmap: e.iter().map(|&v| f64::from(v)).collect(),
            }),
        }
    }
    Ok(out)
}

/// The models a predictions shard holds, in first-row order.
pub fn models_in(batch: &RecordBatch) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    if let Some(m) = batch
        .column_by_name("model")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
    {
        for r in 0..m.len() {
            if !out.iter().any(|x| x == m.value(r)) {
                out.push(m.value(r).to_string());
            }
        }
    }
    out
}
