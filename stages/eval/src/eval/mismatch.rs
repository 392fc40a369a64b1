//! The automatic mismatch test, in the spirit of GENEA 2023/2026's
//! mismatch protocol (raters pick the matched speech; 50% is chance).
//!
//! The agreement of motion with speech is the Pearson correlation between
//! the motion's activity and the speech's onset strength (librosa's
//! envelope at the motion's frames), both smoothed by a Gaussian of
//! [`AGREEMENT_SIGMA_S`], over the frames both have. The activity is read in
//! rotation space: each beat joint's angular speed in its parent's frame
//! (the angle between neighbouring frames' local rotations), over that
//! joint's mean angular speed in natural motion, as `ln(ratio + `
//! [`ACTIVITY_FLOOR`]`)`, averaged over the joints. Local rotations keep a
//! nod of the head or a flick of the wrist from being drowned by the sway
//! of the spine that every position below it inherits; the logarithm keeps
//! a few fast strokes from deciding a correlation that rests and moves
//! should decide. Both were chosen on natural motion of three corpora
//! (the README shows the sweep).
//!
//! Each sequence's motion is scored with its own speech and with every
//! other sequence's speech; its win share is the share of those others its
//! own speech beats (ties one half); the value is the mean over sequences,
//! 0.5 being chance. The null distribution is the agreements with other
//! speech (their mean and 2.5/97.5 percentiles are reported).
//!
//! Owns these per-sequence computations. Must not read files: callers hand
//! in the local rotations and the 16 kHz speech.

use std::collections::BTreeMap;

use gesture_motion::geometry::rotation::{angle_between, expmap_to_quat};
use gesture_signal::audio::onset::onset_strength;
use rayon::prelude::*;

use super::speech::{HOP, SPEECH_RATE};

/// Smoothing of both envelopes of the agreement score, s.
pub const AGREEMENT_SIGMA_S: f64 = 0.1;
/// Added to each joint's speed ratio before the logarithm: a joint at rest
/// counts as a tenth of its mean speed, not as minus infinity.
pub const ACTIVITY_FLOOR: f64 = 0.1;

/// The agreement score's two choices (the defaults are the test's; others
/// only for the sweep, `stages/examples/mismatch_sweep.rs`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Agreement {
    /// Gaussian smoothing of both envelopes, s.
    pub sigma_s: f64,
    /// `Some(floor)`: `ln(ratio + floor)` per joint; `None`: the ratios.
    pub floor: Option<f64>,
}

impl Default for Agreement {
    fn default() -> Self {
        Self {
            sigma_s: AGREEMENT_SIGMA_S,
            floor: Some(ACTIVITY_FLOOR),
        }
    }
}

/// One system's beat rotations by sequence.
pub type BeatSequences = BTreeMap<String, BeatRotations>;

/// One sequence's beat joints' local rotations on its motion's frame grid.
#[derive(Debug, Clone, PartialEq)]
pub struct BeatRotations {
    pub fps: f64,
    pub joints: usize,
    /// `frames * 3 * joints` exp maps (rad), joint-major within a frame.
    pub expmap: Vec<f64>,
}

impl BeatRotations {
    /// The joints `columns` of `expmap`, which holds `width` joints a frame.
    pub fn select(expmap: &[f64], width: usize, columns: &[usize], fps: f64) -> Self {
        let frames = expmap.len() / (3 * width).max(1);
        let mut out = Vec::with_capacity(frames * 3 * columns.len());
        for f in 0..frames {
            for &j in columns {
                let at = (f * width + j) * 3;
                out.extend_from_slice(&expmap[at..at + 3]);
            }
        }
        Self {
            fps,
            joints: columns.len(),
            expmap: out,
        }
    }

    pub fn frames(&self) -> usize {
        self.expmap.len() / (3 * self.joints).max(1)
    }

    /// Each joint's angular speed per frame, rad/s: the angle between
    /// neighbouring frames' rotations, the mean of the two steps around a
    /// frame (one step at the ends), as central differences are.
    pub fn angular_speeds(&self) -> Vec<Vec<f64>> {
        let n = self.frames();
        (0..self.joints)
            .map(|j| {
                let q = |f: usize| {
                    let at = (f * self.joints + j) * 3;
                    expmap_to_quat([0, 1, 2].map(|a| self.expmap[at + a]))
                };
                let steps: Vec<f64> = (1..n)
                    .map(|f| angle_between(q(f - 1), q(f)) * self.fps)
                    .collect();
                (0..n)
                    .map(
                        |f| match (f.checked_sub(1).map(|p| steps[p]), steps.get(f)) {
                            (Some(a), Some(b)) => 0.5 * (a + b),
                            (Some(a), None) | (None, Some(&a)) => a,
                            (None, None) => 0.0,
                        },
                    )
                    .collect()
            })
            .collect()
    }
}

/// Each joint's mean angular speed (rad/s) over every frame of `seqs`.
pub fn mean_angular_speeds<'a>(seqs: impl Iterator<Item = &'a BeatRotations>) -> Vec<f64> {
    let (mut sum, mut frames) = (Vec::new(), 0usize);
    for s in seqs {
        let v = s.angular_speeds();
        if sum.is_empty() {
            sum = vec![0.0; v.len()];
        }
        for (t, j) in sum.iter_mut().zip(&v) {
            *t += j.iter().sum::<f64>();
        }
        frames += s.frames();
    }
    sum.iter().map(|t| t / frames.max(1) as f64).collect()
}

/// The motion's smoothed activity per frame ([the module's rule](self));
/// joints natural motion holds still (mean speed 0) are left out.
pub fn activity(r: &BeatRotations, mean_speed: &[f64], a: &Agreement) -> Vec<f64> {
    let speeds = r.angular_speeds();
    let moving: Vec<usize> = (0..r.joints)
        .filter(|&j| mean_speed.get(j).is_some_and(|m| *m > 0.0))
        .collect();
    let raw: Vec<f64> = (0..r.frames())
        .map(|f| {
            moving
                .iter()
                .map(|&j| {
                    let ratio = speeds[j][f] / mean_speed[j];
                    a.floor.map_or(ratio, |floor| (ratio + floor).ln())
                })
                .sum::<f64>()
                / moving.len().max(1) as f64
        })
        .collect();
    smooth(&raw, a.sigma_s * r.fps)
}

/// The speech's smoothed onset strength at `frames` frames of `fps`.
pub fn speech_envelope(speech: &[f32], frames: usize, fps: f64, a: &Agreement) -> Vec<f64> {
    let env = onset_strength(speech, f64::from(SPEECH_RATE), HOP);
    let rate = f64::from(SPEECH_RATE) / HOP as f64;
    let at: Vec<f64> = (0..frames)
        .map_while(|f| {
            let x = f as f64 / fps * rate;
            let i = x.floor() as usize;
            (i + 1 < env.len()).then(|| env[i] + (env[i + 1] - env[i]) * (x - i as f64))
        })
        .collect();
    smooth(&at, a.sigma_s * fps)
}

/// Gaussian smoothing with reflected ends.
fn smooth(x: &[f64], sigma: f64) -> Vec<f64> {
    let r = (3.0 * sigma).ceil() as isize;
    let kernel: Vec<f64> = (-r..=r)
        .map(|k| (-(k * k) as f64 / (2.0 * sigma * sigma)).exp())
        .collect();
    let total: f64 = kernel.iter().sum();
    let n = x.len() as isize;
    (0..n)
        .map(|i| {
            kernel
                .iter()
                .zip(-r..=r)
                .map(|(w, k)| {
                    let mut j = i + k;
                    if j < 0 {
                        j = -j;
                    }
                    if j >= n {
                        j = 2 * n - 2 - j;
                    }
                    w * x[j.clamp(0, n - 1) as usize]
                })
                .sum::<f64>()
                / total
        })
        .collect()
}

/// None when either series holds still: a held pose's angular speeds are
/// round-off (1e-17 rad), whose correlation would be noise.
fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    let (a, b) = (&a[..n], &b[..n]);
    let still = |x: &[f64]| {
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| {
                (l.min(*v), h.max(*v))
            });
        hi - lo <= 1e-9 * (1.0 + hi.abs().max(lo.abs()))
    };
    if still(a) || still(b) {
        return None;
    }
    let (ma, mb) = (
        a.iter().sum::<f64>() / n as f64,
        b.iter().sum::<f64>() / n as f64,
    );
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 0.0 && sbb > 0.0).then(|| sab / (saa * sbb).sqrt())
}

/// The mismatch test of one system: each sequence's win share, and the
/// matched and mismatched agreements (the null distribution).
pub struct Mismatch {
    pub wins: BTreeMap<String, f64>,
    pub matched: Vec<f64>,
    pub null: Vec<f64>,
}

/// `envelopes`: each sequence's speech envelope at the motion's frames
/// ([`speech_envelope`] with the same `a`); `mean_speed`: natural motion's
/// per-joint mean angular speed.
pub fn mismatch(
    seqs: &BeatSequences,
    envelopes: &BTreeMap<String, Vec<f64>>,
    mean_speed: &[f64],
    a: &Agreement,
) -> Mismatch {
    let names: Vec<&String> = seqs.keys().filter(|k| envelopes.contains_key(*k)).collect();
    // (sequence, win share, own agreement, agreements with other speech)
    type PerSequence = (String, Option<f64>, Option<f64>, Vec<f64>);
    let per: Vec<PerSequence> = names
        .par_iter()
        .map(|name| {
            let act = activity(&seqs[*name], mean_speed, a);
            let own = pearson(&act, &envelopes[*name]);
            let others: Vec<f64> = names
                .iter()
                .filter(|o| *o != name)
                .filter_map(|o| pearson(&act, &envelopes[*o]))
                .collect();
            let share = own.filter(|_| !others.is_empty()).map(|m| {
                others
                    .iter()
                    .map(|x| match m.total_cmp(x) {
                        std::cmp::Ordering::Greater => 1.0,
                        std::cmp::Ordering::Equal => 0.5,
                        std::cmp::Ordering::Less => 0.0,
                    })
                    .sum::<f64>()
                    / others.len() as f64
            });
            ((*name).clone(), share, own, others)
        })
        .collect();
    let mut out = Mismatch {
        wins: BTreeMap::new(),
        matched: Vec::new(),
        null: Vec::new(),
    };
    for (name, share, own, others) in per {
        if let Some(s) = share {
            out.wins.insert(name, s);
        }
        out.matched.extend(own);
        out.null.extend(others);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angular_speed_of_a_steady_turn_is_its_rate() {
        // One joint turning about z at 2 rad/s, 30 fps.
        let fps = 30.0;
        let expmap: Vec<f64> = (0..10)
            .flat_map(|f| [0.0, 0.0, 2.0 * f as f64 / fps])
            .collect();
        let r = BeatRotations::select(&expmap, 1, &[0], fps);
        for s in &r.angular_speeds()[0] {
            assert!((s - 2.0).abs() < 1e-9, "{s}");
        }
    }

    #[test]
    fn a_held_pose_has_no_agreement() {
        let expmap: Vec<f64> = (0..60).flat_map(|_| [0.3, -0.2, 0.1]).collect();
        let r = BeatRotations::select(&expmap, 1, &[0], 30.0);
        let a = activity(&r, &[1.0], &Agreement::default());
        let speech: Vec<f64> = (0..60).map(|f| f64::from(f % 7)).collect();
        assert_eq!(pearson(&a, &speech), None);
    }

    #[test]
    fn motion_that_moves_with_its_speech_beats_other_speech() {
        // Three sequences whose joint moves while its own "speech" is loud.
        let fps = 30.0;
        let bursts = [[20, 60], [40, 90], [70, 100]];
        let (mut seqs, mut envs) = (BTreeMap::new(), BTreeMap::new());
        for (k, b) in bursts.iter().enumerate() {
            let loud = |f: usize| b.iter().any(|&c| f.abs_diff(c) < 8);
            let mut angle = 0.0;
            let expmap: Vec<f64> = (0..120)
                .flat_map(|f| {
                    angle += if loud(f) { 0.1 } else { 0.001 };
                    [angle, 0.0, 0.0]
                })
                .collect();
            let name = format!("s{k}");
            seqs.insert(name.clone(), BeatRotations::select(&expmap, 1, &[0], fps));
            envs.insert(
                name,
                smooth(
                    &(0..120)
                        .map(|f| f64::from(u8::from(loud(f))))
                        .collect::<Vec<_>>(),
                    3.0,
                ),
            );
        }
        let mean = mean_angular_speeds(seqs.values());
        let m = mismatch(&seqs, &envs, &mean, &Agreement::default());
        assert_eq!(m.wins.values().copied().collect::<Vec<_>>(), vec![1.0; 3]);
        assert_eq!(m.null.len(), 6);
    }
}
