//! Acoustic features for alignment (the MFA 1.x / Kaldi recipe): 13 MFCCs
//! (coefficient 0 is the log frame energy) every 10 ms from 25 ms Hamming
//! windows of 16 kHz audio, cepstral mean normalisation over the recording
//! (GENEA recordings are one speaker each), then deltas and delta-deltas:
//! 39 values per frame.
//!
//! Frame `t` is centred on `t * 10 ms + 5 ms`, so a boundary between frames
//! `t - 1` and `t` lies exactly at `t * 10 ms`: alignments land on the 10 ms
//! grid without a half-frame offset.

use gesture_core::InputError;
use gesture_signal::audio::{delta, mfcc, resample};

pub const SAMPLE_RATE: u32 = 16_000;
/// Frame step in seconds.
pub const FRAME_S: f64 = 0.01;
pub const NUM_CEPS: usize = 13;
/// Values per frame: MFCCs, deltas, delta-deltas.
pub const DIMS: usize = 3 * NUM_CEPS;

/// Frames of one recording, frame-major (`frames x DIMS`).
#[derive(Debug, Clone, PartialEq)]
pub struct Features {
    pub data: Vec<f32>,
}

impl Features {
    pub fn frames(&self) -> usize {
        self.data.len() / DIMS
    }

    pub fn frame(&self, t: usize) -> &[f32] {
        &self.data[t * DIMS..(t + 1) * DIMS]
    }

    /// Frames `range` as their own block.
    pub fn slice(&self, range: std::ops::Range<usize>) -> &[f32] {
        &self.data[range.start * DIMS..range.end * DIMS]
    }
}

fn mfcc_params() -> mfcc::MfccParams {
    mfcc::MfccParams {
        sample_rate: f64::from(SAMPLE_RATE),
        numcep: NUM_CEPS,
        ..mfcc::MfccParams::default()
    }
}

/// Kaldi's dither: Gaussian noise of one 16-bit step (seeded, so features
/// stay reproducible). Digital silence would otherwise give log energies at
/// the floor, which makes every frame whose deltas see an onset look unlike
/// silence and pulls onsets ~40 ms early.
fn dither(x: &mut [f32]) {
    let mut rng = gesture_core::rng::Rng::new(0x5eed_d17e);
    for v in x.iter_mut() {
        *v += (rng.normal() / 32768.0) as f32;
    }
}

/// The 39-D features of a whole recording (mono samples at `rate` Hz):
/// `floor(duration / 10 ms)` frames.
pub fn features(samples: &[f32], rate: u32) -> Result<Features, InputError> {
    let mut x = resample(samples, rate, SAMPLE_RATE)?;
    dither(&mut x);
    let p = mfcc_params();
    let (len, step) = mfcc::frame_geometry(&p);
    let frames = x.len() / step;
    if frames < 2 {
        return Err(InputError::new(format!(
            "audio too short to align: {} samples at {rate} Hz",
            samples.len()
        )));
    }
    // Centre frame t on t*step + step/2: the window starts len/2 - step/2 earlier.
    let lead = len / 2 - step / 2;
    let mut padded = vec![0.0f32; lead];
    padded.extend_from_slice(&x);
    let ceps = mfcc::Mfcc::new(p).compute(&padded);
    let mut stat: Vec<Vec<f64>> = (0..NUM_CEPS)
        .map(|c| (0..frames).map(|t| ceps[t * NUM_CEPS + c]).collect())
        .collect();
    for series in &mut stat {
        let mean = series.iter().sum::<f64>() / frames as f64;
        series.iter_mut().for_each(|v| *v -= mean);
    }
    let d1: Vec<Vec<f64>> = stat.iter().map(|s| delta(s, 2)).collect();
    let d2: Vec<Vec<f64>> = d1.iter().map(|s| delta(s, 2)).collect();
    let mut data = Vec::with_capacity(frames * DIMS);
    for t in 0..frames {
        for block in [&stat, &d1, &d2] {
            data.extend(block.iter().map(|s| s[t] as f32));
        }
    }
    Ok(Features { data })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn frame_count_and_normalised_means() {
        let rate = 16_000;
        let x: Vec<f32> = (0..rate * 2)
            .map(|i| {
                let t = i as f32 / rate as f32;
                0.3 * (2.0 * std::f32::consts::PI * 220.0 * t).sin() * (1.0 + (3.0 * t).sin())
            })
            .collect();
        let f = features(&x, rate).unwrap();
        assert_eq!(f.frames(), 200);
        for c in 0..NUM_CEPS {
            let mean: f64 = (0..f.frames())
                .map(|t| f64::from(f.frame(t)[c]))
                .sum::<f64>()
                / f.frames() as f64;
            assert!(mean.abs() < 1e-4, "coefficient {c} mean {mean}");
        }
        assert!(f.data.iter().all(|v| v.is_finite()));
    }

    #[test]
    fn a_click_shows_at_its_frame() {
        // Energy (c0) peaks in the frame centred nearest the click.
        let rate = 16_000;
        let mut x = vec![0.0f32; rate as usize];
        for (i, v) in x.iter_mut().enumerate() {
            *v = 1e-4 * ((i * 7919 % 101) as f32 / 101.0 - 0.5);
        }
        let click = 5_360; // 335 ms: centre of frame 33
        for v in &mut x[click - 40..click + 40] {
            *v = 0.5;
        }
        let f = features(&x, rate).unwrap();
        let peak = (0..f.frames())
            .max_by(|&a, &b| f.frame(a)[0].total_cmp(&f.frame(b)[0]))
            .unwrap();
        assert_eq!(peak, 33);
    }

    #[test]
    fn too_short_is_an_error() {
        assert!(features(&[0.0; 100], 16_000).is_err());
    }
}
