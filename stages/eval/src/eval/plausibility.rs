//! Plausibility: what a viewer would call broken, counted per frame.
//!
//! - jitter: frames whose jerk (the third difference of the positions,
//!   cm/s^3, its norm averaged over the evaluated joints) exceeds natural
//!   motion's 99th percentile (so natural motion itself scores about 1%);
//! - out of range: frames where a joint's rotation (exp map or axis-angle
//!   component) lies outside natural motion's range for it (the training
//!   split's in the pipeline, the reference folder's in `gesture evaluate`)
//!   by more than [`RANGE_MARGIN`] of its width (at least [`RANGE_FLOOR_RAD`]);
//! - hands in torso: frames where a wrist lies inside the capsule around
//!   the spine chain (the segment from the root to the neck, radius
//!   [`TORSO_RADIUS`] times that frame's shoulder width);
//! - frozen: frames inside stretches of [`FROZEN_S`] or more where every
//!   evaluated joint moves slower than [`FROZEN_CM_S`];
//! - still wrists: wrist speeds (each wrist's, frame to frame, as the speed
//!   histogram pools them) below [`FROZEN_CM_S`]: the first bin of the
//!   histogram the Hellinger distance compares. Not a fault: natural motion
//!   holds still often (44% on the demo's test split), and a model that
//!   regresses to the mean seldom does; a measure of holding still.
//!
//! Each is a share of frames: per sequence (count, frames), pooled.
//!
//! Owns these rules. Must not read files.

use super::positions::Positions;

/// The torso capsule's radius, in shoulder widths (the upper arms' roots, about
/// 26 cm on ZEGGS: 4 cm, so a hand resting on the belly is not inside; natural
/// ZEGGS motion has 0.4% of its frames inside, 4.8% at 0.35).
pub const TORSO_RADIUS: f64 = 0.15;
/// A frozen stretch's shortest duration, s.
pub const FROZEN_S: f64 = 2.0;
/// The speed below which a joint is still, cm/s.
pub const FROZEN_CM_S: f64 = 1.0;
/// A rotation counts as out of range beyond this share of the range's
/// width past either end, and at least [`RANGE_FLOOR_RAD`]: a channel natural
/// motion holds constant would otherwise flag every model's round-off.
pub const RANGE_MARGIN: f64 = 0.05;
/// The least margin, rad.
pub const RANGE_FLOOR_RAD: f64 = 0.01;

/// The joints the torso rule reads, by index.
#[derive(Debug, Clone, Copy)]
pub struct Torso {
    pub root: usize,
    pub neck: usize,
    pub shoulders: (usize, usize),
    pub wrists: (usize, usize),
}

impl Torso {
    /// The torso joints among `joints` (the GENEA 2020 names or smplx's).
    pub fn find(joints: &[String]) -> Option<Self> {
        let at = |n: &str| joints.iter().position(|j| j == n);
        let of = |names: [&str; 6]| -> Option<Self> {
            Some(Self {
                root: at(names[0])?,
                neck: at(names[1])?,
                shoulders: (at(names[2])?, at(names[3])?),
                wrists: (at(names[4])?, at(names[5])?),
            })
        };
        of([
            "Hips",
            "Neck",
            "RightArm",
            "LeftArm",
            "RightHand",
            "LeftHand",
        ])
        .or_else(|| {
            of([
                "pelvis",
                "neck",
                "right_shoulder",
                "left_shoulder",
                "right_wrist",
                "left_wrist",
            ])
        })
    }
}

/// Each frame's jerk, averaged over joints (frames - 3 values).
pub fn frame_jerks(p: &Positions) -> Vec<f64> {
    let (frames, joints) = (p.frames(), p.joints.len());
    let at = |f: usize, j: usize, a: usize| p.values[(f * joints + j) * 3 + a];
    (3..frames)
        .map(|f| {
            (0..joints)
                .map(|j| {
                    (0..3)
                        .map(|a| {
                            let d = at(f, j, a) - 3.0 * at(f - 1, j, a) + 3.0 * at(f - 2, j, a)
                                - at(f - 3, j, a);
                            (d * p.fps.powi(3)).powi(2)
                        })
                        .sum::<f64>()
                        .sqrt()
                })
                .sum::<f64>()
                / joints.max(1) as f64
        })
        .collect()
}

/// What natural motion sets: the jerk threshold and each rotation value's range.
#[derive(Debug, Clone)]
pub struct Reference {
    pub jerk_p99: f64,
    pub range: Vec<(f64, f64)>,
}

impl Reference {
    /// From natural motion's positions and its rotations (row-major, `dim` wide).
    pub fn new<'a>(
        positions: impl IntoIterator<Item = &'a Positions>,
        rotations: impl IntoIterator<Item = &'a [f64]>,
        dim: usize,
    ) -> Self {
        let mut jerks: Vec<f64> = positions.into_iter().flat_map(frame_jerks).collect();
        jerks.sort_by(f64::total_cmp);
        let jerk_p99 = if jerks.is_empty() {
            f64::INFINITY
        } else {
            let at = 0.99 * (jerks.len() - 1) as f64;
            let (lo, hi) = (at.floor() as usize, at.ceil() as usize);
            jerks[lo] + (jerks[hi] - jerks[lo]) * (at - lo as f64)
        };
        let mut range = vec![(f64::INFINITY, f64::NEG_INFINITY); dim];
        for r in rotations {
            for row in r.chunks_exact(dim.max(1)) {
                for ((lo, hi), v) in range.iter_mut().zip(row) {
                    *lo = lo.min(*v);
                    *hi = hi.max(*v);
                }
            }
        }
        Self { jerk_p99, range }
    }
}

/// One sequence's counts.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct Counts {
    pub frames: usize,
    pub jitter: usize,
    /// Frames whose rotations were checked (0 without rotations).
    pub rotation_frames: usize,
    pub out_of_range: usize,
    pub in_torso: usize,
    pub frozen: usize,
    /// Wrist speeds counted (two per frame after the first; 0 without wrists).
    pub wrist_speeds: usize,
    pub still_wrists: usize,
}

/// Distance from `x` to the segment `a`-`b`.
fn to_segment(x: [f64; 3], a: [f64; 3], b: [f64; 3]) -> f64 {
    let ab: Vec<f64> = (0..3).map(|i| b[i] - a[i]).collect();
    let ax: Vec<f64> = (0..3).map(|i| x[i] - a[i]).collect();
    let len2: f64 = ab.iter().map(|v| v * v).sum();
    let t = if len2 > 0.0 {
        (ab.iter().zip(&ax).map(|(p, q)| p * q).sum::<f64>() / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (0..3)
        .map(|i| (ax[i] - t * ab[i]).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// The counts of `p` (and its rotations, `dim` wide, when given).
pub fn counts(
    p: &Positions,
    rotations: Option<&[f64]>,
    r: &Reference,
    torso: Option<Torso>,
) -> Counts {
    let (frames, joints) = (p.frames(), p.joints.len());
    let pos = |f: usize, j: usize| -> [f64; 3] {
        let i = (f * joints + j) * 3;
        [p.values[i], p.values[i + 1], p.values[i + 2]]
    };
    let mut c = Counts {
        frames,
        jitter: frame_jerks(p).iter().filter(|&&j| j > r.jerk_p99).count(),
        ..Counts::default()
    };
    if let Some(rot) = rotations {
        let dim = r.range.len().max(1);
        for row in rot.chunks_exact(dim) {
            c.rotation_frames += 1;
            let out = row.iter().zip(&r.range).any(|(v, (lo, hi))| {
                let margin = (RANGE_MARGIN * (hi - lo)).max(RANGE_FLOOR_RAD);
                *v < lo - margin || *v > hi + margin
            });
            c.out_of_range += usize::from(out);
        }
    }
    if let Some(t) = torso {
        for f in 0..frames {
            let (root, neck) = (pos(f, t.root), pos(f, t.neck));
            let (rs, ls) = (pos(f, t.shoulders.0), pos(f, t.shoulders.1));
            let width = (0..3).map(|i| (rs[i] - ls[i]).powi(2)).sum::<f64>().sqrt();
            let inside = [t.wrists.0, t.wrists.1]
                .iter()
                .any(|&w| to_segment(pos(f, w), root, neck) < TORSO_RADIUS * width);
            c.in_torso += usize::from(inside);
        }
        for f in 1..frames {
            for w in [t.wrists.0, t.wrists.1] {
                let (a, b) = (pos(f - 1, w), pos(f, w));
                let d = (0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt();
                c.wrist_speeds += 1;
                c.still_wrists += usize::from(d * p.fps < FROZEN_CM_S);
            }
        }
    }
    // Still frames: every joint slower than the threshold (backward differences).
    let still: Vec<bool> = (0..frames)
        .map(|f| {
            f > 0
                && (0..joints).all(|j| {
                    let (a, b) = (pos(f - 1, j), pos(f, j));
                    let d = (0..3).map(|i| (b[i] - a[i]).powi(2)).sum::<f64>().sqrt();
                    d * p.fps < FROZEN_CM_S
                })
        })
        .collect();
    let need = (FROZEN_S * p.fps).ceil() as usize;
    let mut run = 0;
    for s in still.iter().chain([&false]) {
        if *s {
            run += 1;
            continue;
        }
        if run >= need {
            c.frozen += run;
        }
        run = 0;
    }
    c
}

#[cfg(test)]
mod tests {
    use super::*;

    fn line(frames: usize, f: impl Fn(usize) -> [f64; 3]) -> Positions {
        Positions {
            joints: vec!["a".into()],
            fps: 20.0,
            values: (0..frames).flat_map(f).collect(),
        }
    }

    #[test]
    fn a_held_pose_is_frozen_a_spike_is_jitter_and_segments_measure_distance() {
        let still = line(100, |_| [1.0, 2.0, 3.0]);
        let smooth = line(100, |i| [i as f64, 0.0, 0.0]);
        let r = Reference::new([&smooth], std::iter::empty(), 0);
        let c = counts(&still, None, &r, None);
        assert_eq!((c.frozen, c.jitter), (99, 0));
        let mut spiky = smooth.clone();
        spiky.values[50 * 3] += 5.0;
        let c = counts(&spiky, None, &r, None);
        assert_eq!((c.frozen, c.jitter), (0, 4));
        assert!((to_segment([0.0, 1.0, 0.0], [0.0; 3], [2.0, 0.0, 0.0]) - 1.0).abs() < 1e-12);
        assert!((to_segment([3.0, 0.0, 0.0], [0.0; 3], [2.0, 0.0, 0.0]) - 1.0).abs() < 1e-12);
    }
}
