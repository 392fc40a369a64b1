//! The measures that read the speech beside the motion: the Leaderboard's
//! beat consistency and the two-way beat score ([`super::beat_consistency`])
//! with their null baselines; the mismatch test is [`super::mismatch`].
//!
//! Owns these per-sequence computations. Must not read files: callers hand
//! in the positions and the 16 kHz speech.

use std::collections::BTreeMap;

use super::beat_consistency::{SequenceBeats, audio_span, sequence_beats};
use super::positions::Positions;
use gesture_signal::audio::onset::onset_times;
use rayon::prelude::*;

/// The speech sample rate of BC (the Leaderboard's 16 kHz).
pub const SPEECH_RATE: u32 = 16000;
/// The onset detector's hop, samples.
pub const HOP: usize = 512;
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
