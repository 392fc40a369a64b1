//! Motion features (paper 2.3) and the inverse path back to BVH.
//!
//! Forward: the selected joints' local rotations (the paper's 15 upper-body
//! joints by default) become exponential maps, slerp-resampled from the BVH
//! rate to the shared frame grid (`k / fps` s) and made continuous over the
//! recording (of the equivalent maps `axis * (angle + 2 pi n)` the one
//! nearest the previous frame is kept). Features are hip-centric: the root's
//! translation and rotation are not in `expmap` (they are kept in their own
//! columns).
//!
//! Inverse: exponential maps -> optional Savitzky-Golay smoothing at the
//! model rate -> slerp upsampling to the output rate -> Euler angles in each
//! joint's own channel order (nearest to the previous frame) -> a BVH with the
//! original skeleton, every other channel (root, legs, fingers) taken from a
//! reference pose.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow::array::{
    ArrayRef, FixedSizeListArray, Float32Array, Float64Array, Int32Array, Int64Array, ListArray,
    StringArray,
};
use arrow::buffer::OffsetBuffer;
use arrow::datatypes::{DataType, Field};
use arrow::record_batch::RecordBatch;
use gesture_schemas::{FrameGrid, MOTION, MOTION_STATS};
use serde::{Deserialize, Serialize};

use crate::bvh::Bvh;
use crate::columns::{MeanStd, float_list};
use crate::error::{InputError, Issue};
use crate::fk::{local_rotation, local_translation, rotation_channels};
use crate::output::ShardOutput;
use crate::rotation::{self, Axis, Quat};
use crate::savgol::savgol;
use crate::segment::sentence_frames;

/// Version of the motion code; bump when its output changes for the same input.
pub const VERSION: u32 = 1;

/// The paper's 15 upper-body joints (section 2.3), in feature order.
pub const PAPER_JOINTS: [&str; 15] = [
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
];

/// Parquet metadata key listing the joints of `expmap`, comma-separated.
pub const JOINTS_KEY: &str = "gesture.joints";

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MotionParams {
    /// Joints whose rotations become features, in feature order.
    pub joints: Vec<String>,
    /// How far a sentence may run past the end of the motion before it is
    /// dropped rather than padded with the last frame, s.
    pub end_tolerance_s: f64,
}

impl Default for MotionParams {
    fn default() -> Self {
        Self {
            joints: PAPER_JOINTS.map(String::from).to_vec(),
            end_tolerance_s: 0.1,
        }
    }
}

/// Indices of `names` in the skeleton; each must have three rotation channels.
pub fn select_joints(b: &Bvh, names: &[String]) -> Result<Vec<usize>, InputError> {
    let mut out = Vec::with_capacity(names.len());
    for n in names {
        let Some(i) = b.joint_index(n) else {
            let all: Vec<&str> = b.joints.iter().map(|j| j.name.as_str()).collect();
            return Err(InputError::new(format!(
                "joint '{n}' is not in the skeleton; its joints are: {}",
                all.join(", ")
            )));
        };
        let r = rotation_channels(&b.joints[i]).len();
        if r != 3 {
            return Err(InputError::new(format!(
                "joint '{n}' has {r} rotation channels; exponential maps need 3"
            )));
        }
        out.push(i);
    }
    Ok(out)
}

/// Rotation axes of a joint's channels, in order (it has three: see [`select_joints`]).
fn axes_of(b: &Bvh, joint: usize) -> [Axis; 3] {
    let r = rotation_channels(&b.joints[joint]);
    [r[0].0, r[1].0, r[2].0]
}

/// The selected joints' motion on the frame grid, for a whole recording.
#[derive(Debug, Clone, PartialEq)]
pub struct GridMotion {
    pub fps: f64,
    pub frames: usize,
    /// `frames * 3 * joints`, joint-major within a frame.
    pub expmap: Vec<f64>,
    pub root_position: Vec<[f64; 3]>,
    pub root_rotation: Vec<[f64; 3]>,
}

/// Where grid frame time `t` falls between source frames: (index, weight of the next).
fn source_position(t: f64, src_fps: f64, src_frames: usize) -> (usize, f64) {
    let pos = t * src_fps;
    // Snap times that are on a source frame up to float noise (20 fps from 60).
    let pos = if (pos - pos.round()).abs() < 1e-6 {
        pos.round()
    } else {
        pos
    };
    let last = src_frames.saturating_sub(1);
    if pos >= last as f64 {
        return (last, 0.0);
    }
    let i = pos.floor().max(0.0) as usize;
    (i, (pos - i as f64).max(0.0))
}

/// Grid frames whose instants fall within the motion (up to its last frame).
pub fn grid_frames(b: &Bvh, fps: f64) -> usize {
    let n = b.num_frames();
    if n == 0 {
        return 0;
    }
    let last_t = (n - 1) as f64 * b.frame_time;
    (last_t * fps + 1e-6).floor() as usize + 1
}

/// Sample the selected joints (and the root) on the grid `k / fps`, k < `frames`.
pub fn sample_on_grid(b: &Bvh, joints: &[usize], fps: f64, frames: usize) -> GridMotion {
    let src_fps = b.fps();
    let n = b.num_frames();
    let mut expmap = Vec::with_capacity(frames * joints.len() * 3);
    let mut root_position = Vec::with_capacity(frames);
    let mut root_rotation = Vec::with_capacity(frames);
    let mut prev = vec![[0.0; 3]; joints.len() + 1];
    for k in 0..frames {
        let (i, u) = source_position(k as f64 / fps, src_fps, n);
        let (fa, fb) = (b.frame(i), b.frame((i + 1).min(n - 1)));
        let q_at = |j: usize| {
            let qa = local_rotation(&b.joints[j], fa);
            if u == 0.0 {
                qa
            } else {
                rotation::slerp(qa, local_rotation(&b.joints[j], fb), u)
            }
        };
        for (slot, &j) in joints.iter().enumerate() {
            let r = rotation::quat_to_expmap_near(q_at(j), prev[slot]);
            prev[slot] = r;
            expmap.extend_from_slice(&r);
        }
        let r = rotation::quat_to_expmap_near(q_at(0), prev[joints.len()]);
        prev[joints.len()] = r;
        root_rotation.push(r);
        let (pa, pb) = (
            local_translation(&b.joints[0], fa),
            local_translation(&b.joints[0], fb),
        );
        root_position.push([0, 1, 2].map(|c| pa[c] + u * (pb[c] - pa[c])));
    }
    GridMotion {
        fps,
        frames,
        expmap,
        root_position,
        root_rotation,
    }
}

/// Stage `motion`: the frames of every sentence of one recording, from its
/// parsed BVH (None: the recording has no motion, and gets no rows).
pub fn motion_table(
    sentences: &RecordBatch,
    bvh: Option<&Bvh>,
    params: &MotionParams,
) -> Result<ShardOutput, InputError> {
    let sentences = sentence_frames(sentences)?;
    let mut out = Rows::default();
    let mut issues = Vec::new();
    let mut stats = BTreeMap::new();
    let mut metadata = BTreeMap::new();
    metadata.insert(JOINTS_KEY.to_string(), params.joints.join(","));
    let Some(b) = bvh else {
        return Ok(ShardOutput {
            batch: out.finish(0)?,
            issues,
            stats,
            metadata,
        });
    };
    let joints = select_joints(b, &params.joints)?;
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
            .or_insert_with(|| sample_on_grid(b, &joints, f, grid_frames(b, f)));
        let count = i64::from(count);
        let end_frame = first + count;
        let overshoot_s = (end_frame - grid.frames as i64) as f64 / f;
        if first < 0 || overshoot_s > params.end_tolerance_s {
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
        let n = self.frame.len();
        let schema = MOTION.schema();
        let list_field =
            |name: &str| match schema.field_with_name(name).map(|f| f.data_type().clone()) {
                Ok(DataType::List(f)) | Ok(DataType::FixedSizeList(f, _)) => f,
                _ => Arc::new(Field::new("item", DataType::Float32, true)),
            };
        let offsets = OffsetBuffer::from_lengths(std::iter::repeat_n(dims, n));
        let expmap = ListArray::new(
            list_field("expmap"),
            offsets,
            Arc::new(Float32Array::from(self.expmap)),
            None,
        );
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

/// The mean pose of `b`'s frames, as one frame of channel values: each
/// joint's rotation is the normalised sum of its quaternions (signs aligned
/// to the first frame's), written back in the joint's channel order;
/// position channels are averaged. A reference pose for the inverse path.
pub fn mean_pose(b: &Bvh) -> Vec<f32> {
    let n = b.num_frames();
    let mut out = vec![0.0f32; b.channels_per_frame()];
    if n == 0 {
        return out;
    }
    for j in &b.joints {
        let rot = rotation_channels(j);
        if rot.len() == 3 {
            let first = local_rotation(j, b.frame(0));
            let mut sum = [0.0; 4];
            for f in 0..n {
                let q = local_rotation(j, b.frame(f));
                let sign = if q.iter().zip(first).map(|(a, c)| a * c).sum::<f64>() < 0.0 {
                    -1.0
                } else {
                    1.0
                };
                for k in 0..4 {
                    sum[k] += sign * q[k];
                }
            }
            let near = [0, 1, 2].map(|c| f64::from(b.frame(0)[rot[c].1]));
            let e = rotation::quat_to_euler(
                rotation::normalize(sum),
                &[rot[0].0, rot[1].0, rot[2].0],
                near,
            );
            for c in 0..3 {
                out[rot[c].1] = e[c] as f32;
            }
        }
        for (i, ch) in j.channels.iter().enumerate() {
            let idx = j.first_channel + i;
            if !ch.is_rotation() || rot.len() != 3 {
                out[idx] =
                    ((0..n).map(|f| f64::from(b.frame(f)[idx])).sum::<f64>() / n as f64) as f32;
            }
        }
    }
    out
}

/// How to turn exponential maps back into a BVH.
#[derive(Debug, Clone)]
pub struct InverseParams {
    /// Rate of the exponential maps, Hz.
    pub fps_in: f64,
    /// Rate of the BVH to write, Hz.
    pub fps_out: f64,
    /// Savitzky-Golay (window, order) applied at `fps_in`, if any.
    pub smooth: Option<(usize, usize)>,
}

/// A BVH on `skeleton`'s hierarchy from `expmap` (`frames * 3 * joints.len()`
/// values), every channel not driven by the joints taken from `reference`
/// (one frame of channel values).
pub fn expmaps_to_bvh(
    skeleton: &Bvh,
    joints: &[usize],
    expmap: &[f64],
    reference: &[f32],
    p: &InverseParams,
) -> Result<Bvh, InputError> {
    let dims = joints.len() * 3;
    let channels = skeleton.channels_per_frame();
    if reference.len() != channels {
        return Err(InputError::new(format!(
            "reference pose has {} channel values, the skeleton {channels}",
            reference.len()
        )));
    }
    if dims == 0 || !expmap.len().is_multiple_of(dims) {
        return Err(InputError::new(format!(
            "{} exp-map values are not whole frames of {dims}",
            expmap.len()
        )));
    }
    if !(p.fps_in > 0.0 && p.fps_out > 0.0) {
        return Err(InputError::new("frame rates must be positive"));
    }
    let n_in = expmap.len() / dims;
    let mut data = expmap.to_vec();
    if let Some((window, order)) = p.smooth {
        for d in 0..dims {
            let series: Vec<f64> = (0..n_in).map(|i| data[i * dims + d]).collect();
            let smoothed = savgol(&series, window, order)
                .map_err(|e| InputError::at("--smooth", e.to_string()))?;
            for (i, v) in smoothed.into_iter().enumerate() {
                data[i * dims + d] = v;
            }
        }
    }
    let quats: Vec<Quat> = data
        .chunks(3)
        .map(|r| rotation::expmap_to_quat([r[0], r[1], r[2]]))
        .collect();
    let n_out = if n_in == 0 {
        0
    } else {
        (((n_in - 1) as f64 / p.fps_in) * p.fps_out + 1e-6).floor() as usize + 1
    };
    let axes: Vec<[Axis; 3]> = joints.iter().map(|&j| axes_of(skeleton, j)).collect();
    let slots: Vec<Vec<usize>> = joints
        .iter()
        .map(|&j| {
            rotation_channels(&skeleton.joints[j])
                .iter()
                .map(|c| c.1)
                .collect()
        })
        .collect();
    let mut motion = Vec::with_capacity(n_out * channels);
    let mut prev = reference.to_vec();
    for m in 0..n_out {
        let (i, u) = source_position(m as f64 / p.fps_out, p.fps_in, n_in);
        let mut frame = reference.to_vec();
        for (s, _) in joints.iter().enumerate() {
            let qa = quats[i * joints.len() + s];
            let q = if u == 0.0 {
                qa
            } else {
                rotation::slerp(qa, quats[(i + 1).min(n_in - 1) * joints.len() + s], u)
            };
            let near = [0, 1, 2].map(|c| f64::from(prev[slots[s][c]]));
            let e = rotation::quat_to_euler(q, &axes[s], near);
            for c in 0..3 {
                frame[slots[s][c]] = e[c] as f32;
            }
        }
        motion.extend_from_slice(&frame);
        prev = frame;
    }
    Ok(Bvh {
        joints: skeleton.joints.clone(),
        frame_time: 1.0 / p.fps_out,
        motion,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bvh::parse;
    use crate::fk::global_transforms;

    /// A Trinity-named chain at 60 fps with smooth motion (<= 1 Hz).
    fn smooth_bvh(frames: usize) -> Bvh {
        let names = [
            "Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
        ];
        let mut s = String::from(
            "HIERARCHY\nROOT Hips\n{\nOFFSET 0 90 0\nCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
        );
        for n in &names[1..] {
            s.push_str(&format!(
                "JOINT {n}\n{{\nOFFSET 0 8 1\nCHANNELS 3 Zrotation Xrotation Yrotation\n"
            ));
        }
        s.push_str("End Site\n{\nOFFSET 0 5 0\n}\n");
        for _ in &names {
            s.push_str("}\n");
        }
        s.push_str(&format!(
            "MOTION\nFrames: {frames}\nFrame Time: {}\n",
            1.0 / 60.0
        ));
        for i in 0..frames {
            let t = i as f64 / 60.0;
            let mut v = vec![
                5.0 * (0.3 * t).sin(),
                90.0,
                0.0,
                10.0 * (0.5 * t).sin(),
                0.0,
                20.0 * t.sin(),
            ];
            for j in 1..names.len() {
                let w = 2.0 * std::f64::consts::PI * (0.2 + 0.1 * j as f64);
                v.extend([
                    30.0 * (w * t).sin(),
                    20.0 * (w * t + 1.0).cos(),
                    40.0 * (0.7 * w * t).sin(),
                ]);
            }
            let line: Vec<String> = v.iter().map(|x| format!("{x:.5}")).collect();
            s.push_str(&line.join(" "));
            s.push('\n');
        }
        parse(&s).unwrap()
    }

    fn chain() -> Vec<String> {
        [
            "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
        ]
        .map(String::from)
        .to_vec()
    }

    #[test]
    fn same_rate_round_trip_reproduces_rotations_and_positions() {
        let b = smooth_bvh(120);
        let joints = select_joints(&b, &chain()).unwrap();
        let g = sample_on_grid(&b, &joints, 60.0, grid_frames(&b, 60.0));
        assert_eq!(g.frames, 120);
        let back = expmaps_to_bvh(
            &b,
            &joints,
            &g.expmap,
            b.frame(0),
            &InverseParams {
                fps_in: 60.0,
                fps_out: 60.0,
                smooth: None,
            },
        )
        .unwrap();
        assert_eq!(back.num_frames(), 120);
        for f in 0..120 {
            for &j in &joints {
                let a = local_rotation(&b.joints[j], b.frame(f));
                let c = local_rotation(&back.joints[j], back.frame(f));
                assert!(rotation::angle_between(a, c) < 1e-4, "frame {f} joint {j}");
            }
        }
    }

    #[test]
    fn sixty_to_twenty_to_sixty_stays_within_the_stated_bound() {
        // Bound: slerp between 20 fps samples of motion at <= 1 Hz and <= 40 deg
        // amplitude deviates at most A (2 pi f)^2 h^2 / 8 ~ 0.009 rad; 0.01 is checked.
        let b = smooth_bvh(600);
        let joints = select_joints(&b, &chain()).unwrap();
        let g = sample_on_grid(&b, &joints, 20.0, grid_frames(&b, 20.0));
        assert_eq!(g.frames, 200);
        let back = expmaps_to_bvh(
            &b,
            &joints,
            &g.expmap,
            b.frame(0),
            &InverseParams {
                fps_in: 20.0,
                fps_out: 60.0,
                smooth: None,
            },
        )
        .unwrap();
        assert_eq!(back.num_frames(), 598);
        let mut worst: f64 = 0.0;
        for f in 0..back.num_frames() {
            for &j in &joints {
                let a = local_rotation(&b.joints[j], b.frame(f));
                let c = local_rotation(&back.joints[j], back.frame(f));
                worst = worst.max(rotation::angle_between(a, c));
            }
        }
        assert!(worst < 0.01, "worst {worst} rad");
        // Frames on the 20 fps grid come back exactly (hip-centric: root zeroed).
        let hip_centric = |b: &Bvh, f: usize| {
            let mut v = b.frame(f).to_vec();
            v[..6].fill(0.0);
            global_transforms(b, &v)
        };
        let (a, c) = (hip_centric(&b, 30), hip_centric(&back, 30));
        for &j in &joints {
            let d: f64 = (0..3)
                .map(|k| (a[j].1[k] - c[j].1[k]).powi(2))
                .sum::<f64>()
                .sqrt();
            assert!(d < 1e-3, "{d}");
        }
    }

    #[test]
    fn mean_pose_of_a_symmetric_swing_is_the_middle() {
        let b = smooth_bvh(2);
        let mut two = b.clone();
        // Frame 0 and frame 1 differ only by +-10 deg about Spine's Z.
        let spine = b.joint_index("Spine").unwrap();
        let c = b.joints[spine].first_channel;
        let frames = two.motion.len() / 2;
        two.motion[c] = 10.0;
        two.motion[frames + c] = -10.0;
        for k in 0..frames {
            if k != c {
                two.motion[frames + k] = two.motion[k];
            }
        }
        let m = mean_pose(&two);
        assert!(m[c].abs() < 1e-4, "{}", m[c]);
        assert_eq!(m[c + 1], two.motion[c + 1]);
    }

    #[test]
    fn missing_joints_are_named_with_the_skeleton() {
        let b = smooth_bvh(2);
        let e = select_joints(&b, &["Spine".into(), "LeftHand".into()])
            .unwrap_err()
            .to_string();
        assert!(
            e.contains(
                "joint 'LeftHand' is not in the skeleton; its joints are: Hips, Spine, Spine1"
            ),
            "{e}"
        );
    }

    #[test]
    fn smoothing_keeps_a_linear_sweep() {
        let b = smooth_bvh(10);
        let joints = select_joints(&b, &chain()[..1]).unwrap();
        let e: Vec<f64> = (0..30).flat_map(|i| [0.01 * i as f64, 0.0, 0.2]).collect();
        let p = InverseParams {
            fps_in: 20.0,
            fps_out: 20.0,
            smooth: Some((9, 3)),
        };
        let out = expmaps_to_bvh(&b, &joints, &e, b.frame(0), &p).unwrap();
        let p0 = InverseParams { smooth: None, ..p };
        let raw = expmaps_to_bvh(&b, &joints, &e, b.frame(0), &p0).unwrap();
        for (a, c) in out.motion.iter().zip(&raw.motion) {
            assert!((a - c).abs() < 1e-3, "{a} vs {c}");
        }
    }
}
