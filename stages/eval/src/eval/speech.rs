//! The measures that read the speech beside the motion: the Leaderboard's
//! beat consistency and the two-way beat score ([`super::beat_consistency`])
//! with their null baselines, and the automatic mismatch test.
//!
//! Mismatch test (in the spirit of GENEA 2023/2026's mismatch protocol,
//! where raters pick the matched speech and 50% is chance): the agreement
//! of motion with speech is the Pearson correlation between the motion's
//! activity (the beat joints' speeds, each over its mean speed, averaged)
//! and the speech's onset strength (librosa's envelope, at the motion's
//! frames), both smoothed by a Gaussian of [`AGREEMENT_SIGMA_S`], over the
//! frames both have. Each sequence's motion is scored with its own speech
//! and with every other sequence's speech; its win share is the share of
//! those others its own speech beats (ties one half); the value is the mean
//! over sequences, 0.5 being chance. The null distribution is the
//! agreements with other speech (their mean and 2.5/97.5 percentiles are
//! reported). What it sees is mostly whether the motion rests when the
//! speech pauses: on whole recordings natural motion wins clearly (the demo,
//! ZEGGS), on 2-6 s sentences of continuous speech it is near chance. The
//! smoothing was chosen on natural motion (the README shows the sweep).
//!
//! Owns these per-sequence computations. Must not read files: callers hand
//! in the positions and the 16 kHz speech.

use std::collections::BTreeMap;

use super::beat_consistency::{SequenceBeats, audio_span, joint_speeds, sequence_beats};
use super::positions::Positions;
use gesture_signal::audio::onset::{onset_strength, onset_times};
use rayon::prelude::*;

/// The speech sample rate of BC (the Leaderboard's 16 kHz).
pub const SPEECH_RATE: u32 = 16000;
/// The onset detector's hop, samples.
pub const HOP: usize = 512;
/// Smoothing of both envelopes of the agreement score, s.
pub const AGREEMENT_SIGMA_S: f64 = 0.1;
/// The lag of the time-shifted null baseline, s.
pub const SHIFT_S: f64 = 1.0;

/// One sequence's speech: its samples at [`SPEECH_RATE`].
pub type Speech = BTreeMap<String, Vec<f32>>;

/// The onsets, s from 2 s in, BC reads for a sequence of `frames` at `fps`.
pub fn bc_onsets(speech: &[f32], frames: usize, fps: f64) -> Vec<f64> {
    let (a, b) = audio_span(frames, fps, f64::from(SPEECH_RATE));
    let b = b.min(speech.len());
    if a >= b {
        return Vec::new();
    }
    onset_times(&speech[a..b], f64::from(SPEECH_RATE), HOP)
}

/// Each sequence's beats against its own speech, and the two null
/// baselines (`shifted`: the onsets moved [`SHIFT_S`] later, wrapping
/// within the span; `other`: the next sequence's speech, in name order).
pub struct BeatScores {
    pub own: BTreeMap<String, SequenceBeats>,
    pub shifted: BTreeMap<String, SequenceBeats>,
    pub other: BTreeMap<String, SequenceBeats>,
}

/// BC's onsets by (sequence, frame count), each detected once however many
/// systems read it (the same speech for every system).
#[derive(Default)]
pub struct Onsets(std::sync::Mutex<BTreeMap<(String, usize), Vec<f64>>>);

impl Onsets {
    /// [`bc_onsets`] of `stem`'s speech for `frames` frames at `fps`.
    pub fn of(&self, speech: &Speech, stem: &str, frames: usize, fps: f64) -> Vec<f64> {
        let key = (stem.to_string(), frames);
        if let Some(v) = self.0.lock().expect("no panic holds it").get(&key) {
            return v.clone();
        }
        let v = bc_onsets(&speech[stem], frames, fps);
        self.0
            .lock()
            .expect("no panic holds it")
            .insert(key, v.clone());
        v
    }
}

/// `with_nulls`: also the two null baselines (natural motion's).
pub fn beat_scores(
    seqs: &BTreeMap<String, Positions>,
    (speech, onsets): (&Speech, &Onsets),
    joints: &[usize],
    mean_speed: &[f64],
    with_nulls: bool,
) -> BeatScores {
    let names: Vec<&String> = seqs.keys().filter(|k| speech.contains_key(*k)).collect();
    let per: Vec<_> = names
        .par_iter()
        .enumerate()
        .map(|(i, name)| {
            let p = &seqs[*name];
            let own = onsets.of(speech, name, p.frames(), p.fps);
            let beats = |o: &[f64]| sequence_beats(p, joints, mean_speed, o);
            let (mut shifted, mut other) = (None, None);
            if with_nulls {
                let span = (p.frames() as f64
                    - 2.0 * super::beat_consistency::trim_frames(p.fps) as f64)
                    / p.fps;
                let mut v: Vec<f64> = own.iter().map(|t| (t + SHIFT_S) % span.max(1e-9)).collect();
                v.sort_by(f64::total_cmp);
                shifted = beats(&v);
                if names.len() > 1 {
                    let next = names[(i + 1) % names.len()];
                    other = beats(&onsets.of(speech, next, p.frames(), p.fps));
                }
            }
            ((*name).clone(), beats(&own), shifted, other)
        })
        .collect();
    let mut out = BeatScores {
        own: BTreeMap::new(),
        shifted: BTreeMap::new(),
        other: BTreeMap::new(),
    };
    for (name, a, b, c) in per {
        for (map, v) in [
            (&mut out.own, a),
            (&mut out.shifted, b),
            (&mut out.other, c),
        ] {
            if let Some(v) = v {
                map.insert(name.clone(), v);
            }
        }
    }
    out
}

/// The per-sequence (numerator, denominator) parts of BC and the two-way
/// score, by metric: their overall values are the ratios of the sums.
pub fn beat_parts(
    b: &BTreeMap<String, SequenceBeats>,
) -> BTreeMap<&'static str, BTreeMap<String, (f64, f64)>> {
    let mut out: BTreeMap<&'static str, BTreeMap<String, (f64, f64)>> = BTreeMap::new();
    for (name, s) in b {
        let w = s.frames as f64;
        let mut put = |m: &'static str, v: (f64, f64)| {
            out.entry(m).or_default().insert(name.clone(), v);
        };
        put("bc_a2m", (s.a2m * w, w));
        put("bc_m2a", (s.m2a * w, w));
        put("beat_precision", (s.hits as f64, s.motion_beats as f64));
        put("beat_recall", (s.onsets_hit as f64, s.onsets as f64));
    }
    out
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

fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 3 {
        return None;
    }
    let (a, b) = (&a[..n], &b[..n]);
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

/// The motion's smoothed activity per frame.
pub fn activity(p: &Positions, joints: &[usize], mean_speed: &[f64]) -> Vec<f64> {
    let s = joint_speeds(p);
    let raw: Vec<f64> = (0..p.frames())
        .map(|f| {
            joints.iter().map(|&j| s[j][f] / mean_speed[j]).sum::<f64>()
                / joints.len().max(1) as f64
        })
        .collect();
    smooth(&raw, AGREEMENT_SIGMA_S * p.fps)
}

/// The speech's smoothed onset strength at `frames` frames of `fps`.
pub fn speech_envelope(speech: &[f32], frames: usize, fps: f64) -> Vec<f64> {
    let env = onset_strength(speech, f64::from(SPEECH_RATE), HOP);
    let rate = f64::from(SPEECH_RATE) / HOP as f64;
    let at: Vec<f64> = (0..frames)
        .map_while(|f| {
            let x = f as f64 / fps * rate;
            let i = x.floor() as usize;
            (i + 1 < env.len()).then(|| env[i] + (env[i + 1] - env[i]) * (x - i as f64))
        })
        .collect();
    smooth(&at, AGREEMENT_SIGMA_S * fps)
}

/// The mismatch test of one system: each sequence's win share, and the
/// matched and mismatched agreements (the null distribution).
pub struct Mismatch {
    pub wins: BTreeMap<String, f64>,
    pub matched: Vec<f64>,
    pub null: Vec<f64>,
}

/// `envelopes`: each sequence's speech envelope at the motion's frames.
pub fn mismatch(
    seqs: &BTreeMap<String, Positions>,
    envelopes: &BTreeMap<String, Vec<f64>>,
    joints: &[usize],
    mean_speed: &[f64],
) -> Mismatch {
    let names: Vec<&String> = seqs.keys().filter(|k| envelopes.contains_key(*k)).collect();
    // (sequence, win share, own agreement, agreements with other speech)
    type PerSequence = (String, Option<f64>, Option<f64>, Vec<f64>);
    let per: Vec<PerSequence> = names
        .par_iter()
        .map(|name| {
            let a = activity(&seqs[*name], joints, mean_speed);
            let own = pearson(&a, &envelopes[*name]);
            let others: Vec<f64> = names
                .iter()
                .filter(|o| *o != name)
                .filter_map(|o| pearson(&a, &envelopes[*o]))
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
