//! Stages `motion` and `motion_stats`: table `sentences` + a recording's
//! parsed motion (BVH or SMPL `.npz`) -> table `motion`; the training split's `motion` tables ->
//! table `motion_stats`.
//!
//! Each sentence takes its frames `frame_start .. frame_start + frame_count`
//! of the recording's grid motion ([`gesture_motion::motion::forward`]), so its rows
//! line up with `audio_features` and `text_features`. Also the motion table of
//! a whole recording (`gesture bvh2features`) and the reader of its `expmap`
//! column (`gesture features2bvh`).
//!
//! Owns: the `motion` and `motion_stats` tables' rows and metadata. Must not
//! touch the motion math (joint selection, resampling, exponential maps:
//! [`gesture_motion::motion`], [`gesture_motion::source`]) nor read files:
//! the caller parses the motion file.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::{
    Array, ArrayRef, FixedSizeListArray, Float32Array, Float64Array, Int32Array, Int64Array,
    StringArray,
};
use arrow_schema::{DataType, Field};
use gesture_schemas::{FrameGrid, MOTION, MOTION_STATS};

use crate::tables::segment::sentence_frames;
use gesture_core::columns::{MeanStd, float_list, float_list_column};
use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;
use gesture_motion::motion::MotionParams;
use gesture_motion::motion::forward::GridMotion;
use gesture_motion::source::SourceMotion;

/// Version of the motion code (these two stages and [`gesture_motion::motion`]); bump
/// when the output of either stage changes for the same input.
pub const VERSION: u32 = 1;

pub use gesture_motion::motion::JOINTS_KEY;

/// Stage `motion`: the frames of every sentence of one recording, from its
/// parsed motion file (None: the recording has no motion, and gets no rows).
pub fn motion_table(
    sentences: &RecordBatch,
    motion: Option<&SourceMotion>,
    params: &MotionParams,
) -> Result<ShardOutput, InputError> {
    let sentences = sentence_frames(sentences)?;
    let mut out = Rows::default();
    let mut issues = Vec::new();
    let mut stats = BTreeMap::new();
    let mut metadata = BTreeMap::new();
    metadata.insert(JOINTS_KEY.to_string(), params.joints.join(","));
    let Some(b) = motion else {
        return Ok(ShardOutput {
            batch: out.finish(0)?,
            issues,
            stats,
            metadata,
        });
    };
    let joints = b.select_joints(&params.joints)?;
    let dims = joints.len() * 3;
    let mut grids: BTreeMap<u64, GridMotion> = BTreeMap::new();
    for s in &sentences {
        let id = s.sentence_id.as_str();
        let Some((first, count)) = s.frames else {
            issues.push(Issue::dropped(
                id,
                InputError::new("sentence has no times, so no motion frames"),
            ));
            continue;
        };
        let f = s.fps;
        let grid = grids
            .entry(f.to_bits())
            .or_insert_with(|| b.sample_on_grid(&joints, f, b.grid_frames(f)));
        let count = i64::from(count);
        let end_frame = first + count;
        let overshoot_s = (end_frame - grid.frames as i64) as f64 / f;
        if !b.valid_between(first as f64 / f, (end_frame - 1) as f64 / f) {
            issues.push(Issue::dropped(
                id,
                InputError::new(
                    "the motion marks frames of this sentence invalid (smplh:is_valid); sentence dropped",
                ),
            ));
            continue;
        }
        if grid.frames == 0 || first < 0 || overshoot_s > params.end_tolerance_s {
            let g = FrameGrid::new(f);
            issues.push(Issue::dropped(
                id,
                InputError::new(format!(
                    "motion covers {:.3} s, the sentence runs to {:.3} s (more than motion.end_tolerance_s = {} s past it); sentence dropped",
                    g.time_of(grid.frames as i64 - 1),
                    g.time_of(end_frame),
                    params.end_tolerance_s
                )),
            ));
            continue;
        }
        for k in 0..count {
            // Frames just past the motion's end repeat its last frame.
            let g = ((first + k) as usize).min(grid.frames - 1);
            out.push(
                &s.recording_id,
                id,
                k as i32,
                (first + k) as f64 / f,
                &grid.expmap[g * dims..(g + 1) * dims],
                grid.root_position[g],
                grid.root_rotation[g],
            );
        }
        *stats.entry("frames".into()).or_insert(0.0) += count as f64;
        *stats.entry("sentences".into()).or_insert(0.0) += 1.0;
    }
    Ok(ShardOutput {
        batch: out.finish(dims)?,
        issues,
        stats,
        metadata,
    })
}

/// A whole recording's grid motion as a motion table: one "sentence" (`id`)
/// holding every frame, frame k at k / fps s (what `gesture bvh2features` writes).
pub fn grid_table(id: &str, g: &GridMotion) -> Result<RecordBatch, InputError> {
    let dims = g.expmap.len().checked_div(g.frames).unwrap_or(0);
    let mut out = Rows::default();
    for k in 0..g.frames {
        out.push(
            id,
            id,
            k as i32,
            k as f64 / g.fps,
            &g.expmap[k * dims..(k + 1) * dims],
            g.root_position[k],
            g.root_rotation[k],
        );
    }
    out.finish(dims)
}

/// The `expmap` column of a motion table as rows of f64, with the row width.
pub fn expmap_rows(batch: &RecordBatch) -> Result<(Vec<f64>, usize), InputError> {
    let (values, width) = float_list(batch, "expmap", "expmap")?;
    Ok((values.into_iter().map(f64::from).collect(), width))
}

/// Each sentence's exp maps (frames x width values, rad), in table order.
pub fn sentences(batch: &RecordBatch) -> Result<Vec<(String, Vec<f64>)>, InputError> {
    let (values, width) = expmap_rows(batch)?;
    let ids = batch
        .column_by_name("sentence_id")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| InputError::at("sentence_id", "missing or not a string column"))?;
    let mut out: Vec<(String, Vec<f64>)> = Vec::new();
    for r in 0..ids.len() {
        let row = &values[r * width..(r + 1) * width];
        match out.last_mut() {
            Some((s, v)) if s == ids.value(r) => v.extend_from_slice(row),
            _ => out.push((ids.value(r).to_string(), row.to_vec())),
        }
    }
    Ok(out)
}

pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    format!(
        "{} sentences, {} frames of motion",
        get("sentences"),
        get("frames")
    )
}

#[derive(Default)]
struct Rows {
    recording: Vec<String>,
    sentence: Vec<String>,
    frame: Vec<i32>,
    time: Vec<f64>,
    expmap: Vec<f32>,
    root_position: Vec<f32>,
    root_rotation: Vec<f32>,
}

impl Rows {
    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        rec: &str,
        id: &str,
        frame: i32,
        t: f64,
        e: &[f64],
        rp: [f64; 3],
        rr: [f64; 3],
    ) {
        self.recording.push(rec.to_string());
        self.sentence.push(id.to_string());
        self.frame.push(frame);
        self.time.push(t);
        self.expmap.extend(e.iter().map(|&x| x as f32));
        self.root_position.extend(rp.map(|x| x as f32));
        self.root_rotation.extend(rr.map(|x| x as f32));
    }

    fn finish(self, dims: usize) -> Result<RecordBatch, InputError> {
        let schema = MOTION.schema();
        let list_field =
            |name: &str| match schema.field_with_name(name).map(|f| f.data_type().clone()) {
                Ok(DataType::List(f)) | Ok(DataType::FixedSizeList(f, _)) => f,
                _ => Arc::new(Field::new("item", DataType::Float32, true)),
            };
        let expmap = float_list_column(&schema, "expmap", self.expmap, dims);
        let fixed3 = |v: Vec<f32>, name: &str| {
            FixedSizeListArray::new(list_field(name), 3, Arc::new(Float32Array::from(v)), None)
        };
        let columns: Vec<ArrayRef> = vec![
            Arc::new(StringArray::from(self.recording)),
            Arc::new(StringArray::from(self.sentence)),
            Arc::new(Int32Array::from(self.frame)),
            Arc::new(Float64Array::from(self.time)),
            Arc::new(expmap),
            Arc::new(fixed3(self.root_position, "root_position")),
            Arc::new(fixed3(self.root_rotation, "root_rotation")),
        ];
        RecordBatch::try_new(schema, columns)
            .map_err(|e| InputError::new(format!("internal: motion batch: {e}")))
    }
}

/// Per-dimension mean and population std of `expmap` over `tables` (the
/// training split's motion shards), as the `motion_stats` table.
pub fn motion_stats(tables: &[RecordBatch], joints: &[String]) -> Result<ShardOutput, InputError> {
    let dims = joints.len() * 3;
    let mut acc = MeanStd::new(dims);
    for t in tables {
        let (values, width) = float_list(t, "expmap", "motion.expmap")?;
        if !values.is_empty() && width != dims {
            return Err(InputError::at(
                "motion.expmap",
                format!(
                    "rows have {width} values, {dims} expected for {} joints",
                    joints.len()
                ),
            ));
        }
        for row in values.chunks_exact(dims.max(1)) {
            acc.add(row.iter().map(|&v| f64::from(v)));
        }
    }
    let (mean, std, n) = acc.finish();
    let joint: Vec<String> = (0..dims).map(|d| joints[d / 3].clone()).collect();
    let axis: Vec<&str> = (0..dims).map(|d| ["x", "y", "z"][d % 3]).collect();
    let columns: Vec<ArrayRef> = vec![
        Arc::new(Int32Array::from((0..dims as i32).collect::<Vec<_>>())),
        Arc::new(StringArray::from(joint)),
        Arc::new(StringArray::from(axis)),
        Arc::new(Float64Array::from(mean)),
        Arc::new(Float64Array::from(std)),
        Arc::new(Int64Array::from(vec![n; dims])),
    ];
    let batch = RecordBatch::try_new(MOTION_STATS.schema(), columns)
        .map_err(|e| InputError::new(format!("internal: motion_stats batch: {e}")))?;
    let mut stats = BTreeMap::new();
    stats.insert("frames".to_string(), n as f64);
    let mut out = ShardOutput::new(batch, Vec::new(), stats);
    out.metadata
        .insert(JOINTS_KEY.to_string(), joints.join(","));
    Ok(out)
}
