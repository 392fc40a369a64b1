//! Audio features (paper 2.2.2): 26 MFCCs, F0, energy and the deltas of F0
//! and energy, from 25 ms windows every 10 ms (100 fps), averaged over each 5
//! frames to the 20 fps frame grid.
//!
//! - Any WAV hound reads; channels averaged; resampled (rubato's FFT
//!   resampler) to `sample_rate` (default 16 kHz) unless already there, so
//!   the features do not depend on the file's rate beyond its band limit.
//! - MFCC: `mfcc` module (python_speech_features conventions, Hamming window).
//! - F0: YIN (`pitch` module), 75-500 Hz. Unvoiced frames get log F0
//!   interpolated linearly between the neighbouring voiced frames (held at
//!   the ends; ln(fmin) when a recording has no voiced frame at all), and the
//!   `voiced` column says which were voiced. Never NaN.
//! - Energy: ln(RMS) of the 25 ms frame before pre-emphasis, RMS floored at 1e-5.
//! - Deltas: the regression delta with N = 2 frames at 100 fps,
//!   `d_t = sum_{n=1..2} n (c_{t+n} - c_{t-n}) / (2 * (1 + 4))`, ends padded
//!   by repetition (python_speech_features' `delta`).
//! - 100 -> 20 fps: grid frame k (at k / 20 s) is the mean of 100 fps frames
//!   5k .. 5k + 4, those that exist: past the end of the audio a frame
//!   repeats the last one, so every sentence has exactly its `frame_count`
//!   rows.

pub mod mfcc;
pub mod onset;
pub mod pitch;

use rubato::audioadapter_buffers::direct::InterleavedSlice;
use rubato::{Fft, FixedSync, Resampler};
use serde::{Deserialize, Serialize};

use gesture_core::error::InputError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AudioParams {
    /// Analysis rate the audio is resampled to, Hz.
    pub sample_rate: u32,
    /// Mel filters.
    pub nfilt: usize,
    /// MFCCs kept (at most nfilt).
    pub numcep: usize,
    /// Sinusoidal liftering parameter; 0 turns it off.
    pub ceplifter: usize,
    /// Lowest F0 searched, Hz.
    pub f0_min_hz: f64,
    /// Highest F0 searched, Hz.
    pub f0_max_hz: f64,
    /// YIN's absolute threshold: the period is the first dip of the
    /// normalised difference below it.
    pub period_threshold: f64,
    /// A frame is voiced when the normalised difference at its period is below this.
    pub voicing_threshold: f64,
    /// Frames quieter than this RMS (full scale = 1) are unvoiced.
    pub silence_rms: f64,
    /// Frames quieter than this fraction of the recording's loudest frame (RMS) are unvoiced.
    pub silence_relative: f64,
    /// Regression window of the deltas, frames at 100 fps.
    pub delta_window: usize,
}

/// Voicing decision: chosen against Praat's autocorrelation tracker on the
/// real-speech fixtures (pipeline/benches/voicing.sh, README "Audio features").
pub const VOICING_THRESHOLD: f64 = 0.4;
pub const SILENCE_RELATIVE: f64 = 0.03;

impl Default for AudioParams {
    fn default() -> Self {
        Self {
            sample_rate: 16000,
            nfilt: 26,
            numcep: 26,
            ceplifter: 22,
            f0_min_hz: 75.0,
            f0_max_hz: 500.0,
            period_threshold: 0.2,
            voicing_threshold: VOICING_THRESHOLD,
            silence_rms: 1e-3,
            silence_relative: SILENCE_RELATIVE,
            delta_window: 2,
        }
    }
}

/// 100 fps features of a whole recording.
#[derive(Debug, Clone, PartialEq)]
pub struct Frames100 {
    pub numcep: usize,
    /// `frames x numcep`.
    pub mfcc: Vec<f64>,
    pub log_f0: Vec<f64>,
    pub energy: Vec<f64>,
    pub delta_log_f0: Vec<f64>,
    pub delta_energy: Vec<f64>,
    pub voiced: Vec<bool>,
}

impl Frames100 {
    pub fn len(&self) -> usize {
        self.log_f0.len()
    }

    pub fn is_empty(&self) -> bool {
        self.log_f0.is_empty()
    }
}

/// One frame of the model-rate table.
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub mfcc: Vec<f32>,
    pub log_f0: f32,
    pub energy: f32,
    pub delta_log_f0: f32,
    pub delta_energy: f32,
    pub voiced: f32,
}

/// Resample mono `x` from `from` Hz to `to` Hz (rubato FFT resampler, delay trimmed).
pub fn resample(x: &[f32], from: u32, to: u32) -> Result<Vec<f32>, InputError> {
    if from == to {
        return Ok(x.to_vec());
    }
    let err = |e: String| InputError::new(format!("resampling {from} Hz -> {to} Hz: {e}"));
    let mut r = Fft::<f32>::new(from as usize, to as usize, 1024, 1, FixedSync::Input)
        .map_err(|e| err(e.to_string()))?;
    let input = InterleavedSlice::new(x, 1, x.len()).map_err(|e| err(e.to_string()))?;
    let out = r
        .process_all(&input, x.len(), None)
        .map_err(|e| err(e.to_string()))?;
    Ok(out.take_data())
}

fn params_check(p: &AudioParams) -> Result<(), InputError> {
    let bad =
        |field: &str, why: String| Err(InputError::at(format!("audio_features.{field}"), why));
    if p.sample_rate < 8000 {
        return bad(
            "sample_rate",
            format!("must be at least 8000 Hz, got {}", p.sample_rate),
        );
    }
    if p.numcep == 0 || p.numcep > p.nfilt {
        return bad(
            "numcep",
            format!("must be 1..=nfilt ({}), got {}", p.nfilt, p.numcep),
        );
    }
    if !(p.f0_min_hz > 0.0
        && p.f0_min_hz < p.f0_max_hz
        && p.f0_max_hz <= p.sample_rate as f64 / 4.0)
    {
        return bad(
            "f0_min_hz",
            format!(
                "need 0 < f0_min_hz < f0_max_hz <= sample_rate / 4, got {} and {}",
                p.f0_min_hz, p.f0_max_hz
            ),
        );
    }
    Ok(())
}

/// Regression delta of `x` with half-window `n` (ends padded by repetition).
pub fn delta(x: &[f64], n: usize) -> Vec<f64> {
    let len = x.len();
    if len == 0 || n == 0 {
        return vec![0.0; len];
    }
    let denom = 2.0 * (1..=n).map(|k| (k * k) as f64).sum::<f64>();
    let at = |i: isize| x[i.clamp(0, len as isize - 1) as usize];
    (0..len as isize)
        .map(|t| {
            (1..=n as isize)
                .map(|k| k as f64 * (at(t + k) - at(t - k)))
                .sum::<f64>()
                / denom
        })
        .collect()
}

/// Log F0 with unvoiced frames filled by linear interpolation (see the module doc).
fn fill_unvoiced(f0: &[pitch::Pitch], fmin: f64) -> Vec<f64> {
    let voiced: Vec<usize> = (0..f0.len()).filter(|&i| f0[i].voiced).collect();
    if voiced.is_empty() {
        return vec![fmin.ln(); f0.len()];
    }
    let mut out = vec![0.0; f0.len()];
    let mut next = 0;
    for (i, o) in out.iter_mut().enumerate() {
        while next < voiced.len() && voiced[next] < i {
            next += 1;
        }
        *o = match (
            next.checked_sub(1).map(|k| voiced[k]),
            voiced.get(next).copied(),
        ) {
            (_, Some(b)) if b == i => f0[i].f0.ln(),
            (Some(a), Some(b)) => {
                let u = (i - a) as f64 / (b - a) as f64;
                (1.0 - u) * f0[a].f0.ln() + u * f0[b].f0.ln()
            }
            (Some(a), None) => f0[a].f0.ln(),
            (None, Some(b)) => f0[b].f0.ln(),
            (None, None) => fmin.ln(),
        };
    }
    out
}

/// The 100 fps features of mono `samples` at `rate` Hz.
pub fn features_100(samples: &[f32], rate: u32, p: &AudioParams) -> Result<Frames100, InputError> {
    params_check(p)?;
    let x = resample(samples, rate, p.sample_rate)?;
    let mp = mfcc::MfccParams {
        sample_rate: f64::from(p.sample_rate),
        nfilt: p.nfilt,
        numcep: p.numcep,
        ceplifter: p.ceplifter,
        ..Default::default()
    };
    let m = mfcc::Mfcc::new(mp);
    let (len, step) = m.geometry();
    if x.len() < len {
        return Err(InputError::new(format!(
            "audio is {} samples at {} Hz, shorter than one 25 ms analysis window",
            samples.len(),
            rate
        )));
    }
    let mf = m.compute(&x);
    let frames = mf.len() / p.numcep;
    let pp = pitch::PitchParams {
        sample_rate: f64::from(p.sample_rate),
        fmin: p.f0_min_hz,
        fmax: p.f0_max_hz,
        pick_threshold: p.period_threshold,
        threshold: p.voicing_threshold,
        silence_rms: p.silence_rms,
        silence_relative: p.silence_relative,
        ..Default::default()
    };
    let f0 = pitch::track(&x, frames, &pp);
    let energy: Vec<f64> = (0..frames)
        .map(|f| {
            let fr = &x[(f * step).min(x.len())..(f * step + len).min(x.len())];
            let rms =
                (fr.iter().map(|&v| f64::from(v) * f64::from(v)).sum::<f64>() / len as f64).sqrt();
            rms.max(1e-5).ln()
        })
        .collect();
    let log_f0 = fill_unvoiced(&f0, p.f0_min_hz);
    Ok(Frames100 {
        numcep: p.numcep,
        delta_log_f0: delta(&log_f0, p.delta_window),
        delta_energy: delta(&energy, p.delta_window),
        mfcc: mf,
        log_f0,
        energy,
        voiced: f0.iter().map(|v| v.voiced).collect(),
    })
}

impl Frames100 {
    /// The 100 fps frame `i` as a table frame (clamped to the last frame).
    pub fn frame(&self, i: usize) -> Frame {
        self.mean_of(i.min(self.len() - 1), 1)
    }

    /// Mean of frames `[first, first + n)` that exist (at least the last one).
    fn mean_of(&self, first: usize, n: usize) -> Frame {
        let last = self.len() - 1;
        let (a, b) = if first > last {
            (last, last + 1)
        } else {
            (first, (first + n).min(last + 1))
        };
        let k = (b - a) as f64;
        let mean = |v: &[f64]| (v[a..b].iter().sum::<f64>() / k) as f32;
        let mfcc = (0..self.numcep)
            .map(|c| ((a..b).map(|f| self.mfcc[f * self.numcep + c]).sum::<f64>() / k) as f32)
            .collect();
        Frame {
            mfcc,
            log_f0: mean(&self.log_f0),
            energy: mean(&self.energy),
            delta_log_f0: mean(&self.delta_log_f0),
            delta_energy: mean(&self.delta_energy),
            voiced: (self.voiced[a..b].iter().filter(|&&v| v).count() as f64 / k) as f32,
        }
    }

    /// Grid frame `k` at `fps` (a divisor of 100): the mean of its 100 fps frames.
    pub fn grid_frame(&self, k: usize, fps: f64) -> Frame {
        let per = (100.0 / fps).round().max(1.0) as usize;
        self.mean_of(k * per, per)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn delta_of_a_ramp_is_its_slope_inside() {
        let x: Vec<f64> = (0..10).map(|i| 2.0 * i as f64).collect();
        let d = delta(&x, 2);
        assert!(d[2..8].iter().all(|v| (v - 2.0).abs() < 1e-12), "{d:?}");
        assert!(d[0] < 2.0 && d[0] > 0.0);
    }

    #[test]
    fn unvoiced_gaps_are_interpolated_in_log_f0() {
        let p = |f0: f64, voiced: bool| pitch::Pitch { f0, voiced };
        let f = fill_unvoiced(
            &[
                p(0.0, false),
                p(100.0, true),
                p(0.0, false),
                p(400.0, true),
                p(0.0, false),
            ],
            75.0,
        );
        assert!((f[0] - 100f64.ln()).abs() < 1e-12);
        assert!((f[2] - 200f64.ln()).abs() < 1e-12, "geometric midpoint");
        assert!((f[4] - 400f64.ln()).abs() < 1e-12);
        assert!(
            fill_unvoiced(&[p(0.0, false); 3], 75.0)
                .iter()
                .all(|v| (v - 75f64.ln()).abs() < 1e-12)
        );
    }

    #[test]
    fn any_rate_gives_the_same_features_up_to_the_band_limit() {
        let tone = |rate: u32| -> Vec<f32> {
            (0..rate as usize)
                .map(|i| {
                    (0.3 * (2.0 * std::f64::consts::PI * 200.0 * i as f64 / f64::from(rate)).sin())
                        as f32
                })
                .collect()
        };
        let a = features_100(&tone(16000), 16000, &AudioParams::default()).unwrap();
        let b = features_100(&tone(44100), 44100, &AudioParams::default()).unwrap();
        assert!((a.len() as i64 - b.len() as i64).abs() <= 1);
        for f in 10..90 {
            assert!((a.log_f0[f] - b.log_f0[f]).abs() < 0.01, "frame {f}");
            assert!(
                (a.energy[f] - b.energy[f]).abs() < 0.05,
                "frame {f}: {} vs {}",
                a.energy[f],
                b.energy[f]
            );
            assert!(
                (a.mfcc[f * 26 + 1] - b.mfcc[f * 26 + 1]).abs() < 0.5,
                "frame {f}"
            );
        }
    }

    #[test]
    fn too_short_and_bad_params_are_errors() {
        let e = features_100(&[0.0; 100], 16000, &AudioParams::default()).unwrap_err();
        assert!(
            e.message.contains("shorter than one 25 ms analysis window"),
            "{e}"
        );
        let p = AudioParams {
            numcep: 30,
            ..Default::default()
        };
        assert_eq!(
            features_100(&[0.0; 1000], 16000, &p)
                .unwrap_err()
                .location
                .as_deref(),
            Some("audio_features.numcep")
        );
    }

    #[test]
    fn twenty_fps_frames_average_five_and_repeat_past_the_end() {
        let f = Frames100 {
            numcep: 1,
            mfcc: (0..12).map(f64::from).collect(),
            log_f0: (0..12).map(f64::from).collect(),
            energy: vec![0.0; 12],
            delta_log_f0: vec![0.0; 12],
            delta_energy: vec![0.0; 12],
            voiced: (0..12).map(|i| i % 2 == 0).collect(),
        };
        assert_eq!(f.grid_frame(0, 20.0).log_f0, 2.0);
        assert_eq!(f.grid_frame(1, 20.0).mfcc, vec![7.0]);
        assert_eq!(f.grid_frame(2, 20.0).log_f0, 10.5);
        assert_eq!(f.grid_frame(9, 20.0).log_f0, 11.0);
        assert_eq!(f.grid_frame(0, 20.0).voiced, 0.6);
    }
}
