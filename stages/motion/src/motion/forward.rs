//! Forward path: the selected joints' local rotations (the paper's 15
//! upper-body joints by default) become exponential maps, slerp-resampled
//! from the BVH rate to the shared frame grid (`k / fps` s) and made
//! continuous over the recording (of the equivalent maps
//! `axis * (angle + 2 pi n)` the one nearest the previous frame is kept).
//! Features are hip-centric: the root's translation and rotation are not in
//! `expmap` (they are kept in their own columns).
//!
//! Owns: [`GridMotion`] and the sampling of a parsed BVH on the grid. Must not
//! touch tables or sentences: cutting a recording's grid into sentence rows
//! is the `motion` stage's job (`tables::motion_table`).

use super::source_position;
use crate::geometry::fk::{local_rotation, local_translation};
use crate::geometry::rotation::{self, Quat};
use gesture_formats::bvh::Bvh;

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
    let source = Source {
        fps: b.fps(),
        frames: b.num_frames(),
        rotation: |slot: usize, f: usize| {
            let j = joints.get(slot).copied().unwrap_or(0);
            local_rotation(&b.joints[j], b.frame(f))
        },
        root_position: |f: usize| local_translation(&b.joints[0], b.frame(f)),
    };
    sample(&source, joints.len(), fps, frames)
}

/// A recording's motion as the sampler reads it, whatever its file: the
/// local rotation of feature slot `slot` (`slot == joints`: the root) at
/// source frame `f`, and the root's position there.
pub struct Source<R, P> {
    pub fps: f64,
    pub frames: usize,
    pub rotation: R,
    pub root_position: P,
}

/// [`GridMotion`] of `joints` feature slots (and the root) from `source`:
/// slerp between the two source frames around each grid instant, then the
/// exponential map nearest the previous frame's.
pub fn sample<R, P>(source: &Source<R, P>, joints: usize, fps: f64, frames: usize) -> GridMotion
where
    R: Fn(usize, usize) -> Quat,
    P: Fn(usize) -> [f64; 3],
{
    let n = source.frames;
    let mut expmap = Vec::with_capacity(frames * joints * 3);
    let mut root_position = Vec::with_capacity(frames);
    let mut root_rotation = Vec::with_capacity(frames);
    let mut prev = vec![[0.0; 3]; joints + 1];
    for k in 0..frames {
        let (i, u) = source_position(k as f64 / fps, source.fps, n);
        let (fa, fb) = (i, (i + 1).min(n - 1));
        let q_at = |slot: usize| {
            let qa = (source.rotation)(slot, fa);
            if u == 0.0 {
                qa
            } else {
                rotation::slerp(qa, (source.rotation)(slot, fb), u)
            }
        };
        for (slot, last) in prev.iter_mut().enumerate().take(joints) {
            let r = rotation::quat_to_expmap_near(q_at(slot), *last);
            *last = r;
            expmap.extend_from_slice(&r);
        }
        let r = rotation::quat_to_expmap_near(q_at(joints), prev[joints]);
        prev[joints] = r;
        root_rotation.push(r);
        let (pa, pb) = ((source.root_position)(fa), (source.root_position)(fb));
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
