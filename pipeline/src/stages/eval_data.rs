//! What the evaluation stages read: each recording's sentences of motion
//! (exp maps at the frame grid's rate) with the recording's skeleton and
//! mean pose, so that any exp maps of its sentences (natural, reconstructed,
//! predicted) become positions the same way; and the systems the
//! `evaluate` stage scores beside natural motion (the pooled sentences, the
//! mismatched control, the models' predictions, the beats).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::rng::seed_of;
use gesture_eval::eval::beats::parse_beats;
use gesture_eval::eval::positions::{Positions, expmap_positions};
use gesture_formats::bvh::Bvh;
use gesture_formats::npz;
use gesture_formats::smpl::{BodyModel, parse_body_model};
use gesture_motion::motion::inverse::{InverseParams, expmaps_to_bvh, mean_pose};
use gesture_motion::motion::select_joints;
use gesture_motion::source::{BODY_MODEL_KEY, SourceMotion};
use gesture_nn::gesture::predict::{PredictedSentence, model_sentences, models_in};
use gesture_stages::tables::motion_table;

use super::plan::corpus_file;
use super::{CorpusIn, Ctx, Family, Inputs, corpus_fingerprint};

/// The families an evaluation reads, one member per recording; the
/// evaluate stage takes each split's ([`Family::split`]), the FGD fit the
/// train split's as they are.
pub const MOTION_OF: Family = Family::named("motion");
pub const RECORDINGS_OF: Family = Family::named("recordings");
pub const PREDICTIONS_OF: Family = Family::named("predictions");
/// Corpus files: each recording's `Beats/<recording>.csv`.
pub const BEATS_OF: Family = Family::named("beats");

/// Input name of `[motion] body_model` (SMPL-X / SMPL-H builds).
const BODY_MODEL: CorpusIn = CorpusIn("body_model");

/// Add the body model file `path` (`[motion] body_model`; absolute, or
/// relative to the corpus folder) as an input, when set.
pub fn add_body_model(ctx: &Ctx<'_>, path: &str, inputs: &mut Inputs) {
    if !path.is_empty() {
        inputs.corpus(BODY_MODEL.0, path, corpus_fingerprint(ctx, path));
    }
}

/// The body model of [`add_body_model`], read once for a fit; None when
/// none is set.
pub fn load_body_model(ctx: &Ctx<'_>, inputs: &Inputs) -> Result<Option<BodyModel>, InputError> {
    let Some(path) = inputs.corpus_path(BODY_MODEL) else {
        return Ok(None);
    };
    let named = |e: InputError| InputError::new(format!("{BODY_MODEL_KEY}: {e}")).in_file(path);
    let bytes = ctx.read_corpus(path).map_err(named)?;
    npz::read(&bytes)
        .and_then(|n| parse_body_model(&n))
        .map(Some)
        .map_err(named)
}

/// One recording's motion, by sentence.
pub struct RecordingMotion {
    pub id: String,
    /// The recording's BVH file (corpus-relative), for errors.
    pub file: String,
    pub skeleton: Bvh,
    /// The recording's mean pose: every channel the exp maps do not drive.
    pub reference: Vec<f32>,
    /// (sentence id, exp maps: frames x 3 per joint, rad), in table order.
    pub sentences: Vec<(String, Vec<f64>)>,
    /// Each sentence's first frame time from the recording's start, s.
    pub starts: Vec<f64>,
}

/// Settings shared by the loaders.
pub struct Render<'a> {
    /// The motion table's joints (the exp maps' order).
    pub model_joints: &'a [String],
    /// The evaluated joints.
    pub joints: &'a [String],
    pub fps: f64,
}

impl RecordingMotion {
    /// Read member `id` of `motion` and the recording's motion file (via
    /// member `id` of `recordings`; an SMPL `.npz` on its body's skeleton
    /// from `body`, see [`SourceMotion::skeleton`]); None for a recording
    /// without motion (speech only).
    pub fn load(
        ctx: &Ctx<'_>,
        inputs: &Inputs,
        id: &str,
        (motion, recordings): (&Family, &Family),
        body: Option<&BodyModel>,
    ) -> Result<Option<Self>, InputError> {
        let table = format!("motion/{id}.parquet");
        let motion = inputs.read_member(motion, id)?;
        let recordings = inputs.read_member(recordings, id)?;
        let Some((file, bytes)) = corpus_file(ctx, &recordings, "motion")? else {
            return Ok(None);
        };
        let skeleton = SourceMotion::parse(&file, &bytes)?
            .skeleton(body)
            .map_err(|e| e.in_file(&file))?;
        let sentences = motion_table::sentences(&motion).map_err(|e| e.in_file(&table))?;
        let starts = sentence_starts(&motion).map_err(|e| e.in_file(&table))?;
        Ok(Some(Self {
            id: id.to_string(),
            file: file.clone(),
            reference: mean_pose(&skeleton),
            skeleton,
            sentences,
            starts,
        }))
    }

    /// Exp maps of one of this recording's sentences on its skeleton, at the
    /// frame grid's rate (the previews' motion).
    pub fn bvh(&self, expmap: &[f64], r: &Render<'_>) -> Result<Bvh, InputError> {
        let joints =
            select_joints(&self.skeleton, r.model_joints).map_err(|e| e.in_file(&self.file))?;
        let params = InverseParams {
            fps_in: r.fps,
            fps_out: r.fps,
            smooth: None,
        };
        expmaps_to_bvh(&self.skeleton, &joints, expmap, &self.reference, &params)
            .map_err(|e| e.in_file(&self.file))
    }

    /// Positions of exp maps of one of this recording's sentences.
    pub fn positions(&self, expmap: &[f64], r: &Render<'_>) -> Result<Positions, InputError> {
        expmap_positions(
            &self.skeleton,
            r.model_joints,
            expmap,
            &self.reference,
            r.fps,
            r.joints,
        )
        .map_err(|e| e.in_file(&self.file))
    }
}

/// The recording ids of `family`'s shards.
pub fn ids(inputs: &Inputs, family: &Family) -> Vec<String> {
    inputs
        .tables(family)
        .into_iter()
        .map(|(id, _)| id.to_string())
        .collect()
}

/// The first `time_s` of each run of rows of one sentence, in table order.
fn sentence_starts(b: &arrow_array::RecordBatch) -> Result<Vec<f64>, InputError> {
    use arrow_array::{Float64Array, StringArray};
    let ids = b
        .column_by_name("sentence_id")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| InputError::at("sentence_id", "missing or not a string column"))?;
    let time = b
        .column_by_name("time_s")
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>())
        .ok_or_else(|| InputError::at("time_s", "missing or not Float64"))?;
    let mut out = Vec::new();
    for r in 0..b.num_rows() {
        if r == 0 || ids.value(r) != ids.value(r - 1) {
            out.push(time.value(r));
        }
    }
    Ok(out)
}

/// Every sentence's exp maps of `family`'s shards: (recording, sentence, exp maps).
pub(super) fn pool(
    inputs: &Inputs,
    family: &Family,
) -> Result<Vec<(String, String, Vec<f64>)>, InputError> {
    let mut out = Vec::new();
    for id in ids(inputs, family) {
        let b = inputs.read_member(family, &id)?;
        for (s, v) in
            motion_table::sentences(&b).map_err(|e| e.in_file(&format!("motion/{id}.parquet")))?
        {
            out.push((id.clone(), s, v));
        }
    }
    Ok(out)
}

/// The mismatched control's motion for `sentence` of `recording`
/// (`frames` x `width`): a sentence of another recording, at least as long
/// when one is, drawn by seed; else the longest, repeated. None without
/// another recording.
pub(super) fn mismatched(
    pool: &[(String, String, Vec<f64>)],
    (recording, sentence): (&str, &str),
    frames: usize,
    width: usize,
    seed: u64,
) -> Option<Vec<f64>> {
    let others: Vec<&(String, String, Vec<f64>)> =
        pool.iter().filter(|(r, _, _)| r != recording).collect();
    let long: Vec<_> = others
        .iter()
        .filter(|(_, _, v)| v.len() >= frames * width)
        .collect();
    let pick = seed_of(sentence, seed) as usize;
    let source = match long.len() {
        0 => &others.iter().max_by_key(|(_, _, v)| v.len())?.2,
        n => &long[pick % n].2,
    };
    if source.is_empty() {
        return None;
    }
    Some(
        source
            .iter()
            .copied()
            .cycle()
            .take(frames * width)
            .collect(),
    )
}

pub(super) fn to_f32(v: &[f64]) -> Vec<f32> {
    v.iter().map(|&x| x as f32).collect()
}

/// Every model's predicted sentences of recording `id` in predictions
/// `family`, by model and sentence id; empty when it has no predictions.
pub(super) fn predictions_of(
    inputs: &Inputs,
    family: &Family,
    id: &str,
) -> Result<BTreeMap<String, BTreeMap<String, PredictedSentence>>, InputError> {
    let mut out = BTreeMap::new();
    let Ok(path) = inputs.member_table(family, id) else {
        return Ok(out);
    };
    let file = path.display().to_string();
    let b = inputs.read_member(family, id)?;
    for m in models_in(&b) {
        let sentences = model_sentences(&b, &m).map_err(|e| e.in_file(&file))?;
        out.insert(
            m,
            sentences.into_iter().map(|s| (s.id.clone(), s)).collect(),
        );
    }
    Ok(out)
}

/// The beat onsets of recording `id` in beats `family` (corpus files), if planned.
pub(super) fn beats_of(
    ctx: &Ctx<'_>,
    inputs: &Inputs,
    family: &Family,
    id: &str,
) -> Result<Option<Vec<f64>>, InputError> {
    let Some(rel) = inputs.corpus_member(family, id) else {
        return Ok(None);
    };
    let text = ctx.read_corpus_text(rel)?;
    Ok(Some(
        parse_beats(&text, rel)?
            .into_iter()
            .map(|b| b.onset_s)
            .collect(),
    ))
}

/// Each sentence's speech of `rec` at BC's 16 kHz, from its first frame
/// for its frames (`width` values each) at `fps` (its `recordings` member);
/// a recording without audio adds nothing.
pub(super) fn sentence_speech(
    ctx: &Ctx<'_>,
    inputs: &Inputs,
    (recordings, rec): (&Family, &RecordingMotion),
    width: usize,
    fps: f64,
    out: &mut gesture_eval::eval::speech::Speech,
) -> Result<(), InputError> {
    use gesture_eval::eval::speech::SPEECH_RATE;
    let row = inputs.read_member(recordings, &rec.id)?;
    if corpus_file(ctx, &row, "audio")?.is_none() {
        return Ok(());
    }
    let (file, samples, rate) = super::plan::recording_audio(ctx, &row)?;
    let y = gesture_signal::audio::resample(&samples, rate, SPEECH_RATE)
        .map_err(|e| e.in_file(&file))?;
    let sr = f64::from(SPEECH_RATE);
    for ((sentence, expmap), start) in rec.sentences.iter().zip(&rec.starts) {
        let frames = expmap.len() / width.max(1);
        let a = ((start * sr) as usize).min(y.len());
        let b = ((start + frames as f64 / fps) * sr) as usize;
        out.insert(sentence.clone(), y[a..b.min(y.len())].to_vec());
    }
    Ok(())
}

/// The natural positions of every sentence of `split` (the training
/// split's, for BC's mean speeds).
pub(super) fn natural_positions(
    ctx: &Ctx<'_>,
    inputs: &Inputs,
    split: &str,
    body: Option<&BodyModel>,
    render: &Render<'_>,
) -> Result<BTreeMap<String, Positions>, InputError> {
    let (motion, recordings) = (MOTION_OF.split(split), RECORDINGS_OF.split(split));
    let families = (&motion, &recordings);
    let mut out = BTreeMap::new();
    for id in ids(inputs, families.0) {
        let Some(rec) = RecordingMotion::load(ctx, inputs, &id, families, body)? else {
            continue;
        };
        for (sentence, expmap) in &rec.sentences {
            out.insert(sentence.clone(), rec.positions(expmap, render)?);
        }
    }
    Ok(out)
}
