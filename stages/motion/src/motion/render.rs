//! Rendering a recording: its sentences' exp maps (predicted, at the frame
//! grid's rate) placed on the recording's full frame grid, the frames
//! between and around sentences filled, then [`super::inverse`] to a BVH of
//! the audio's full length at the output rate.
//!
//! Fill rule: outside sentences the pose is the training mean (the
//! motion_stats exp maps). After a sentence it blends from the sentence's
//! last frame to the mean, and before one from the mean to its first frame,
//! each over `blend_s` (raised cosine), shortened to half the gap when the
//! gap is shorter than two blends, so the two never overlap and the pose is
//! continuous at every sentence edge.
//!
//! Owns [`RenderParams`], [`fill`] and [`render`]; no files, no tables.

use serde::{Deserialize, Serialize};

use super::inverse::{InverseParams, expmaps_to_bvh};
use gesture_core::error::InputError;
use gesture_formats::bvh::Bvh;

/// The `[render]` params.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RenderParams {
    /// Blend between a sentence edge and the mean pose, s.
    pub blend_s: f64,
    /// The skeleton and the channels the model does not drive (root, legs):
    /// a BVH file relative to the corpus folder; empty: the first training
    /// recording's BVH (by id), its mean pose.
    pub reference: String,
}

impl Default for RenderParams {
    fn default() -> Self {
        Self {
            blend_s: 0.5,
            reference: String::new(),
        }
    }
}

/// One sentence on the grid: its first grid frame and its exp maps
/// (frames x `mean.len()` values).
pub struct Placed<'a> {
    pub first: usize,
    pub expmap: &'a [f64],
}

/// Weight of a sentence edge `distance` frames away, for a blend of `length` frames.
fn ramp(distance: f64, length: f64) -> f64 {
    if length <= 0.0 || distance >= length {
        return 0.0;
    }
    0.5 * (1.0 + (std::f64::consts::PI * distance / length).cos())
}

/// `frames` grid frames of exp maps: `sentences` (in time order, not
/// overlapping) where they are, the mean pose blended in between.
pub fn fill(sentences: &[Placed<'_>], frames: usize, mean: &[f64], blend_frames: f64) -> Vec<f64> {
    let w = mean.len();
    let mut out: Vec<f64> = mean.iter().copied().cycle().take(frames * w).collect();
    // Each sentence as (first, last) grid frames, clipped to the grid.
    let spans: Vec<(usize, usize, &[f64])> = sentences
        .iter()
        .filter(|s| w > 0 && s.expmap.len() >= w)
        .map(|s| (s.first, s.first + s.expmap.len() / w - 1, s.expmap))
        .collect();
    for (k, &(first, last, values)) in spans.iter().enumerate() {
        for f in first..=last.min(frames.saturating_sub(1)) {
            out[f * w..(f + 1) * w].copy_from_slice(&values[(f - first) * w..(f - first + 1) * w]);
        }
        let before = k.checked_sub(1).map(|p| spans[p].1);
        let after = spans.get(k + 1).map(|n| n.0);
        // Blend in before the sentence (from the previous one's end or the start).
        let lead = before.map_or(blend_frames, |b| {
            blend_frames.min((first - b.min(first)) as f64 / 2.0)
        });
        let trail = after.map_or(blend_frames, |a| {
            blend_frames.min((a.max(last) - last) as f64 / 2.0)
        });
        let edge_first = &values[..w];
        let edge_last = &values[values.len() - w..];
        for f in before.map_or(0, |b| b + 1)..first.min(frames) {
            let r = ramp((first - f) as f64, lead);
            for d in 0..w {
                out[f * w + d] += (edge_first[d] - mean[d]) * r;
            }
        }
        for f in last + 1..after.unwrap_or(frames).min(frames) {
            let r = ramp((f - last) as f64, trail);
            for d in 0..w {
                out[f * w + d] += (edge_last[d] - mean[d]) * r;
            }
        }
    }
    out
}

/// A BVH of `duration_s` at `fps_out` on `skeleton` from grid exp maps
/// (`grid_fps`, `joints` of the skeleton, 3 values each), every other
/// channel from `reference`; frames: `duration_s * fps_out`, rounded.
pub fn render(
    skeleton: &Bvh,
    joints: &[usize],
    grid: &[f64],
    grid_fps: f64,
    reference: &[f32],
    fps_out: f64,
    duration_s: f64,
) -> Result<Bvh, InputError> {
    let mut b = expmaps_to_bvh(
        skeleton,
        joints,
        grid,
        reference,
        &InverseParams {
            fps_in: grid_fps,
            fps_out,
            smooth: None,
        },
    )?;
    let want = (duration_s * fps_out).round().max(1.0) as usize;
    let channels = skeleton.channels_per_frame();
    let have = b.num_frames();
    if have > want {
        b.motion.truncate(want * channels);
    } else if have > 0 {
        let last = b.motion[(have - 1) * channels..].to_vec();
        for _ in have..want {
            b.motion.extend_from_slice(&last);
        }
    }
    Ok(b)
}

/// Grid frames that cover `duration_s` at `fps` (the last at or after the end).
pub fn grid_frames_for(duration_s: f64, fps: f64) -> usize {
    (duration_s * fps - 1e-9).ceil().max(0.0) as usize + 1
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_blend_to_the_mean_and_sentences_stay_as_they_are() {
        let mean = [0.0];
        let a = [1.0, 1.0, 1.0];
        let b = [-1.0, -1.0];
        let s = [
            Placed {
                first: 2,
                expmap: &a,
            },
            Placed {
                first: 20,
                expmap: &b,
            },
        ];
        let out = fill(&s, 30, &mean, 4.0);
        assert_eq!(&out[2..5], &a);
        assert_eq!(&out[20..22], &b);
        // Leading gap: ramps up from the mean towards the first frame.
        assert!(out[0] > 0.0 && out[0] < out[1] && out[1] < 1.0);
        // After the first sentence: half-way at 2 frames, the mean from 4.
        assert!((out[6] - 0.5).abs() < 1e-12, "{}", out[6]);
        assert!(out[8..16].iter().all(|v| v.abs() < 1e-12));
        assert!((out[18] + 0.5).abs() < 1e-12);
        assert!(out[22] < 0.0 && out[29] == 0.0);
        // A gap shorter than two blends: each side takes half of it.
        let s2 = [
            Placed {
                first: 0,
                expmap: &a,
            },
            Placed {
                first: 5,
                expmap: &b,
            },
        ];
        let out = fill(&s2, 7, &mean, 4.0);
        let quarter = 0.5 * (1.0 + (std::f64::consts::PI / 1.5).cos());
        assert!((out[3] - quarter).abs() < 1e-12 && (out[4] + quarter).abs() < 1e-12);
        assert!(out[3] > 0.0 && out[4] < 0.0);
    }

    #[test]
    fn grid_covers_the_duration() {
        assert_eq!(grid_frames_for(1.0, 20.0), 21);
        assert_eq!(grid_frames_for(1.01, 20.0), 22);
        assert_eq!(grid_frames_for(0.0, 20.0), 1);
    }
}
