//! What the evaluation stages read: each recording's sentences of motion
//! (exp maps at the frame grid's rate) with the recording's skeleton and
//! mean pose, so that any exp maps of its sentences (natural, reconstructed,
//! predicted) become positions the same way.

use gesture_core::InputError;
use gesture_eval::eval::positions::{Positions, expmap_positions};
use gesture_formats::bvh::{self, Bvh};
use gesture_motion::motion::inverse::{InverseParams, expmaps_to_bvh, mean_pose};
use gesture_motion::motion::select_joints;
use gesture_stages::tables::motion_table;

use super::plan::corpus_file;
use super::{Ctx, Inputs};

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
    /// Read `motion_prefix/<id>` and the recording's BVH (via `rec_prefix/<id>`);
    /// None for a recording without motion (speech only).
    pub fn load(
        ctx: &Ctx<'_>,
        inputs: &Inputs,
        id: &str,
        (motion_prefix, rec_prefix): (&str, &str),
    ) -> Result<Option<Self>, InputError> {
        let table = format!("motion/{id}.parquet");
        let motion = inputs.read(&format!("{motion_prefix}/{id}"))?;
        let recordings = inputs.read(&format!("{rec_prefix}/{id}"))?;
        let Some((file, bytes)) = corpus_file(ctx, &recordings, "motion")? else {
            return Ok(None);
        };
        let skeleton =
            bvh::parse(&String::from_utf8_lossy(&bytes)).map_err(|e| e.in_file(&file))?;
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

/// The recording ids of inputs `<prefix>/<id>`.
pub fn ids(inputs: &Inputs, prefix: &str) -> Vec<String> {
    inputs
        .tables(prefix)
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
