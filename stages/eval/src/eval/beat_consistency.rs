//! Beat consistency (BC) exactly as the GENEA Leaderboard computes it
//! (`emage_evaltools/metric_modified.py`, class `BC`, called from
//! `exp_eval_metrics.py`), and the two-way beat score beside it.
//!
//! Per sequence of `t` frames at `fps`, with `trim = round(2 fps)` frames
//! (60 at BEAT2's 30 fps: the Leaderboard's "ignore the start and end 2s"):
//! - audio beats: the onsets ([`gesture_signal::audio::onset`]) of the
//!   16 kHz speech from 2 s to `(t - trim) / fps` s, times from 2 s;
//! - joint velocities by central differences of the positions over the
//!   whole sequence (one-sided at the ends), each joint's speed divided by
//!   its mean speed (`mean_speed`: EMAGE's `mean_vel_smplxflame_30.npy`
//!   there, which we do not have; the callers pass the natural motion's
//!   per-joint mean speed, see the README);
//! - motion beats of each beat joint: the strict local minima of its
//!   normalised speed over frames `trim .. t - trim` (`argrelextrema`,
//!   order 7, its `clip` mode at the ends), kept where the normalised speed
//!   exceeds 0.10, read at the minimum's index counted from `trim` (the
//!   reference's indexing: it tests the window's index against the whole
//!   sequence's mask; kept so that the numbers are the Leaderboard's);
//!   times `index / fps`;
//! - the Gaussian hit rate `GAHR(a, b) = mean over b of exp(-d^2 / 2 sigma^2)`,
//!   `d` the distance from each `b` to the nearest `a`, sigma 0.3 s:
//!   `a2m` = GAHR(motion beats, audio onsets) (for each onset, the nearest
//!   motion beat), `m2a` = GAHR(audio onsets, motion beats); a joint without
//!   motion beats scores 0 on both; the sequence's value is the mean over
//!   the beat joints;
//! - the overall value is the mean over sequences weighted by `t - 2 trim`.
//!
//! The two-way score counts hits instead: a motion beat within
//! [`HIT_S`] of an onset is a true positive (precision: of motion beats;
//! recall: of onsets hit by a motion beat), pooled over the beat joints
//! and sequences; BC's `m2a` alone does not penalise extra motion beats.
//!
//! Owns these formulas. Must not read files.

use super::positions::Positions;

/// The Gaussian's sigma, s.
pub const SIGMA_S: f64 = 0.3;
/// `argrelextrema`'s order.
pub const ORDER: usize = 7;
/// The normalised speed a motion beat must exceed.
pub const THRESHOLD: f64 = 0.10;
/// Seconds trimmed at both ends.
pub const TRIM_S: f64 = 2.0;
/// The two-way score's hit window, s (either side).
pub const HIT_S: f64 = 0.1;

/// Frames trimmed at each end at `fps`.
pub fn trim_frames(fps: f64) -> usize {
    (TRIM_S * fps).round() as usize
}

/// Each joint's speed per frame, `[joint][frame]`, by the reference's
/// differences (central inside, one-sided at both ends).
pub fn joint_speeds(p: &Positions) -> Vec<Vec<f64>> {
    let (frames, joints) = (p.frames(), p.joints.len());
    let at = |f: usize, j: usize, a: usize| p.values[(f * joints + j) * 3 + a];
    (0..joints)
        .map(|j| {
            (0..frames)
                .map(|f| {
                    if frames < 2 {
                        return 0.0;
                    }
                    let (a, b, span) = match f {
                        0 => (0, 1, 1.0),
                        f if f == frames - 1 => (f - 1, f, 1.0),
                        f => (f - 1, f + 1, 2.0),
                    };
                    let d2: f64 = (0..3).map(|x| (at(b, j, x) - at(a, j, x)).powi(2)).sum();
                    d2.sqrt() * p.fps / span
                })
                .collect()
        })
        .collect()
}

/// `scipy.signal.argrelextrema(x, np.less, order)` with `mode="clip"`.
pub fn local_minima(x: &[f64], order: usize) -> Vec<usize> {
    let n = x.len();
    (0..n)
        .filter(|&i| {
            (1..=order).all(|k| {
                let (lo, hi) = (i.saturating_sub(k), (i + k).min(n - 1));
                x[i] < x[lo] && x[i] < x[hi]
            })
        })
        .collect()
}

/// `GAHR(a, b, sigma)`; None when `b` is empty (the reference divides by 0).
fn gahr(a: &[f64], b: &[f64]) -> Option<f64> {
    if b.is_empty() {
        return None;
    }
    let sum: f64 = b
        .iter()
        .map(|x| {
            let d = a
                .iter()
                .map(|y| (y - x).abs())
                .fold(f64::INFINITY, f64::min);
            (-(d * d) / (2.0 * SIGMA_S * SIGMA_S)).exp()
        })
        .sum();
    Some(sum / b.len() as f64)
}

/// One sequence's beat measures.
#[derive(Debug, Clone, PartialEq)]
pub struct SequenceBeats {
    /// `t - 2 trim`: the sequence's weight.
    pub frames: usize,
    pub a2m: f64,
    pub m2a: f64,
    /// Motion beats within [`HIT_S`] of an onset, over the beat joints.
    pub hits: usize,
    pub motion_beats: usize,
    /// Onsets with a motion beat within [`HIT_S`], summed over the beat joints.
    pub onsets_hit: usize,
    /// Onsets times the number of beat joints.
    pub onsets: usize,
}

/// The motion beats, s from the trim, of each of `joints` (indices into `p`).
pub fn motion_beats(p: &Positions, joints: &[usize], mean_speed: &[f64]) -> Vec<Vec<f64>> {
    let speeds = joint_speeds(p);
    let (t, trim) = (p.frames(), trim_frames(p.fps));
    joints
        .iter()
        .map(|&j| {
            let v: Vec<f64> = speeds[j].iter().map(|s| s / mean_speed[j]).collect();
            if t <= 2 * trim {
                return Vec::new();
            }
            local_minima(&v[trim..t - trim], ORDER)
                .into_iter()
                .filter(|&i| v[i] > THRESHOLD)
                .map(|i| i as f64 / p.fps)
                .collect()
        })
        .collect()
}

/// The audio span BC reads, as sample indices at `sr` for a sequence of
/// `frames` at `fps`: from 2 s to `(frames - trim) / fps` s.
pub fn audio_span(frames: usize, fps: f64, sr: f64) -> (usize, usize) {
    let trim = trim_frames(fps);
    let end = frames.saturating_sub(trim) as f64 / fps;
    ((TRIM_S * sr) as usize, (end * sr) as usize)
}

/// One sequence's BC and two-way counts from its positions, its onsets
/// (s, from 2 s in) and each joint's mean speed; None when the sequence
/// has no onsets or no frames past the trims (the reference fails there).
pub fn sequence_beats(
    p: &Positions,
    joints: &[usize],
    mean_speed: &[f64],
    onsets: &[f64],
) -> Option<SequenceBeats> {
    let trim = trim_frames(p.fps);
    if onsets.is_empty() || p.frames() <= 2 * trim || joints.is_empty() {
        return None;
    }
    let beats = motion_beats(p, joints, mean_speed);
    let near = |x: f64, set: &[f64]| set.iter().any(|y| (x - y).abs() <= HIT_S);
    let mut out = SequenceBeats {
        frames: p.frames() - 2 * trim,
        a2m: 0.0,
        m2a: 0.0,
        hits: 0,
        motion_beats: 0,
        onsets_hit: 0,
        onsets: onsets.len() * joints.len(),
    };
    for b in &beats {
        out.motion_beats += b.len();
        out.hits += b.iter().filter(|&&x| near(x, onsets)).count();
        out.onsets_hit += onsets.iter().filter(|&&x| near(x, b)).count();
        if b.is_empty() {
            continue;
        }
        out.a2m += gahr(b, onsets).unwrap_or(0.0);
        out.m2a += gahr(onsets, b).unwrap_or(0.0);
    }
    out.a2m /= joints.len() as f64;
    out.m2a /= joints.len() as f64;
    Some(out)
}

/// Each joint's mean speed over every frame of `sequences` (the BC
/// normaliser), in `sequences`' joint order; a still joint gets 1.
pub fn mean_speeds<'a>(sequences: impl IntoIterator<Item = &'a Positions>) -> Vec<f64> {
    let (mut sum, mut count) = (Vec::<f64>::new(), 0usize);
    for p in sequences {
        let s = joint_speeds(p);
        sum.resize(s.len(), 0.0);
        for (acc, j) in sum.iter_mut().zip(&s) {
            *acc += j.iter().sum::<f64>();
        }
        count += p.frames();
    }
    sum.iter()
        .map(|s| {
            let m = s / count.max(1) as f64;
            if m > 0.0 { m } else { 1.0 }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn minima_follow_argrelextrema_and_gahr_its_formula() {
        // Minima at 3 and 11; 0 and 14 are edges (compared with themselves).
        let x = [
            0.0, 5.0, 4.0, 1.0, 4.0, 5.0, 6.0, 7.0, 8.0, 7.0, 6.0, 2.0, 6.0, 7.0, 0.0,
        ];
        assert_eq!(local_minima(&x, 2), vec![3, 11]);
        // A plateau is not a strict minimum.
        assert!(local_minima(&[3.0, 1.0, 1.0, 3.0], 1).is_empty());
        let g = gahr(&[1.0], &[1.0, 1.3]).unwrap();
        assert!((g - (1.0 + (-0.5f64).exp()) / 2.0).abs() < 1e-12);
        assert_eq!(gahr(&[1.0], &[]), None);
    }
}
