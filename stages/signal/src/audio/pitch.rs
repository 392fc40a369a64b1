//! F0 by YIN (de Cheveigné & Kawahara 2002): difference function, cumulative
//! mean normalisation, absolute threshold, parabolic interpolation.
//!
//! Computed on the signal decimated to half the analysis rate (8 kHz from
//! 16 kHz: F0 up to 500 Hz needs no more), which halves both the window and
//! the lag range, so a quarter of the work. Frame `m` analyses the samples
//! from `m * hop` on, like the MFCC frames. The period is the first dip
//! below `pick_threshold` (YIN's absolute threshold); a frame is voiced when
//! the normalised difference there is below `threshold`, which may be more
//! lenient (a second, lenient threshold for the period itself would pick
//! the octave above in weakly periodic frames), and its RMS is above both
//! `silence_rms` and `silence_relative` times the loudest frame's.

/// Parameters of the tracker.
#[derive(Debug, Clone, PartialEq)]
pub struct PitchParams {
    /// Rate of the input signal, Hz.
    pub sample_rate: f64,
    pub fmin: f64,
    pub fmax: f64,
    /// Frame step, s.
    pub hop_s: f64,
    /// Integration window, s.
    pub window_s: f64,
    /// The period is YIN's first dip below this (else the global minimum).
    pub pick_threshold: f64,
    /// A frame is voiced when the normalised difference at its period is below this...
    pub threshold: f64,
    /// ...and its RMS above this...
    pub silence_rms: f64,
    /// ...and above this fraction of the loudest frame's RMS.
    pub silence_relative: f64,
}

impl Default for PitchParams {
    fn default() -> Self {
        Self {
            sample_rate: 16000.0,
            fmin: 75.0,
            fmax: 500.0,
            hop_s: 0.01,
            window_s: 0.025,
            pick_threshold: 0.2,
            threshold: 0.2,
            silence_rms: 1e-3,
            silence_relative: 0.0,
        }
    }
}

/// One frame's estimate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pitch {
    /// Hz; meaningful only when voiced.
    pub f0: f64,
    pub voiced: bool,
}

/// sum_j (a_j - b_j)^2 with eight independent partial sums, so that the
/// compiler can vectorise it (a single running f32 sum cannot be reordered).
fn squared_difference(a: &[f32], b: &[f32]) -> f32 {
    let mut acc = [0.0f32; 8];
    let (ca, cb) = (a.chunks_exact(8), b.chunks_exact(8));
    let tail: f32 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| (x - y) * (x - y))
        .sum();
    for (x, y) in ca.zip(cb) {
        for k in 0..8 {
            let e = x[k] - y[k];
            acc[k] += e * e;
        }
    }
    acc.iter().sum::<f32>() + tail
}

/// Halve the rate: a 31-tap windowed-sinc low-pass, then every other sample.
pub fn decimate2(x: &[f32]) -> Vec<f32> {
    const TAPS: usize = 31;
    let half = TAPS / 2;
    // Cut-off at 0.225 of the input rate (3.6 kHz at 16 kHz): 0.9 of the new Nyquist.
    let fc = 0.225;
    let mut h: Vec<f32> = (0..TAPS)
        .map(|i| {
            let m = i as f64 - half as f64;
            let sinc = if m == 0.0 {
                2.0 * fc
            } else {
                (2.0 * std::f64::consts::PI * fc * m).sin() / (std::f64::consts::PI * m)
            };
            (sinc
                * (0.54 - 0.46 * (2.0 * std::f64::consts::PI * i as f64 / (TAPS - 1) as f64).cos()))
                as f32
        })
        .collect();
    let sum: f32 = h.iter().sum();
    h.iter_mut().for_each(|v| *v /= sum);
    // Zero-padded copy, so the inner loop has no bounds to test.
    let mut padded = vec![0.0f32; x.len() + 2 * half];
    padded[half..half + x.len()].copy_from_slice(x);
    (0..x.len().div_ceil(2))
        .map(|o| {
            padded[2 * o..2 * o + TAPS]
                .iter()
                .zip(&h)
                .map(|(a, b)| a * b)
                .sum()
        })
        .collect()
}

/// F0 of `frames` frames of `signal` (at `p.sample_rate`).
pub fn track(signal: &[f32], frames: usize, p: &PitchParams) -> Vec<Pitch> {
    let x = decimate2(signal);
    let sr = p.sample_rate / 2.0;
    let hop = (p.hop_s * sr).round() as usize;
    let w = (p.window_s * sr).round() as usize;
    let tau_min = ((sr / p.fmax).floor() as usize).max(2);
    let tau_max = (sr / p.fmin).ceil() as usize;
    let mut d = vec![0.0f64; tau_max + 2];
    let mut cmnd = vec![1.0f64; tau_max + 2];
    let mut out = Vec::with_capacity(frames);
    let mut buf = vec![0.0f32; w + tau_max + 2];
    let rms: Vec<f64> = (0..frames)
        .map(|m| {
            let frame = x.get(m * hop..(m * hop + w).min(x.len())).unwrap_or(&[]);
            (frame
                .iter()
                .map(|&v| f64::from(v) * f64::from(v))
                .sum::<f64>()
                / w as f64)
                .sqrt()
        })
        .collect();
    let loudest = rms.iter().copied().fold(0.0, f64::max);
    let floor = p.silence_rms.max(p.silence_relative * loudest);
    for (m, &rms) in rms.iter().enumerate() {
        let start = m * hop;
        for (i, b) in buf.iter_mut().enumerate() {
            *b = x.get(start + i).copied().unwrap_or(0.0);
        }
        let frame = &buf[..w];
        // Difference function d(tau) = sum_j (x_j - x_{j+tau})^2, summed in
        // f32 (the compiler vectorises it; 200 terms), kept in f64.
        for (tau, dt) in d.iter_mut().enumerate().skip(1) {
            let lagged = &buf[tau..tau + w];
            *dt = f64::from(squared_difference(frame, lagged));
        }
        // Cumulative mean normalised difference.
        let mut running = 0.0;
        for tau in 1..tau_max + 2 {
            running += d[tau];
            cmnd[tau] = if running > 0.0 {
                d[tau] * tau as f64 / running
            } else {
                1.0
            };
        }
        // First dip below the threshold, followed to its minimum; else the global minimum.
        let mut best = (tau_min..=tau_max)
            .min_by(|&a, &b| cmnd[a].total_cmp(&cmnd[b]))
            .unwrap_or(tau_min);
        if let Some(mut t) = (tau_min..=tau_max).find(|&t| cmnd[t] < p.pick_threshold) {
            while t < tau_max && cmnd[t + 1] < cmnd[t] {
                t += 1;
            }
            best = t;
        }
        let voiced = cmnd[best] < p.threshold && rms > floor;
        // Parabolic interpolation of the minimum.
        let (a, b, c) = (cmnd[best - 1], cmnd[best], cmnd[best + 1]);
        let denom = a - 2.0 * b + c;
        let shift = if denom.abs() > 1e-12 {
            (0.5 * (a - c) / denom).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        out.push(Pitch {
            f0: sr / (best as f64 + shift),
            voiced,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn harmonic(f0: impl Fn(f64) -> f64, seconds: f64) -> Vec<f32> {
        let mut phase = 0.0;
        (0..(seconds * 16000.0) as usize)
            .map(|i| {
                let t = i as f64 / 16000.0;
                phase += 2.0 * std::f64::consts::PI * f0(t) / 16000.0;
                (0.4 * phase.sin() + 0.25 * (2.0 * phase).sin() + 0.15 * (3.0 * phase).sin()) as f32
            })
            .collect()
    }

    #[test]
    fn harmonic_tones_within_two_percent() {
        for f in [80.0, 110.0, 220.0, 330.0, 480.0] {
            let x = harmonic(|_| f, 0.5);
            let p = track(&x, 40, &PitchParams::default());
            for (m, e) in p.iter().enumerate().skip(1).take(35) {
                assert!(e.voiced, "{f} Hz frame {m}");
                assert!((e.f0 - f).abs() / f < 0.02, "{f} Hz frame {m}: {}", e.f0);
            }
        }
    }

    /// A strong second harmonic dips the normalised difference at half the
    /// period (to about 0.35, between the two thresholds): the lenient
    /// voicing threshold must not pick that octave.
    #[test]
    fn the_period_comes_from_the_strict_threshold_and_the_voicing_from_the_lenient_one() {
        let f = 150.0;
        let x: Vec<f32> = (0..8000)
            .map(|i| {
                let ph = 2.0 * std::f64::consts::PI * f * i as f64 / 16000.0;
                (0.25 * ph.sin() + 0.6 * (2.0 * ph).sin() + 0.1 * (3.0 * ph).sin()) as f32
            })
            .collect();
        let lenient = PitchParams {
            threshold: 0.4,
            ..PitchParams::default()
        };
        let both_lenient = PitchParams {
            pick_threshold: 0.4,
            ..lenient.clone()
        };
        let ours = track(&x, 40, &lenient);
        let octave = track(&x, 40, &both_lenient);
        for (m, p) in ours.iter().enumerate().take(38).skip(2) {
            assert!(p.voiced, "frame {m}");
            assert!((p.f0 - f).abs() / f < 0.02, "frame {m}: {}", p.f0);
        }
        assert!(
            (2..38).any(|m| (octave[m].f0 - 2.0 * f).abs() / f < 0.04),
            "a lenient period threshold should take the octave here, or the test shows nothing"
        );
    }

    /// Frames far below the recording's loudest are unvoiced with a relative floor.
    #[test]
    fn quiet_frames_fall_below_the_relative_silence_floor() {
        let mut x = harmonic(|_| 200.0, 0.5);
        let quiet: Vec<f32> = harmonic(|_| 200.0, 0.5).iter().map(|v| v * 0.01).collect();
        x.extend(quiet);
        let p = PitchParams {
            silence_relative: 0.03,
            silence_rms: 0.0,
            ..PitchParams::default()
        };
        let with = track(&x, 100, &p);
        let without = track(
            &x,
            100,
            &PitchParams {
                silence_relative: 0.0,
                ..p.clone()
            },
        );
        assert!((5..45).all(|m| with[m].voiced));
        assert!((55..95).all(|m| !with[m].voiced && without[m].voiced));
    }

    #[test]
    fn a_chirp_is_tracked_within_two_percent() {
        // 100 -> 400 Hz exponential sweep over 1 s.
        let f = |t: f64| 100.0 * 4f64.powf(t);
        let x = harmonic(f, 1.0);
        let p = track(&x, 95, &PitchParams::default());
        for (m, e) in p.iter().enumerate().skip(1).take(90) {
            // The frame's centre of the integration window.
            let t = m as f64 * 0.01 + 0.0125;
            assert!(
                e.voiced && (e.f0 - f(t)).abs() / f(t) < 0.02,
                "frame {m}: {} vs {}",
                e.f0,
                f(t)
            );
        }
    }

    #[test]
    fn silence_and_white_noise_are_unvoiced() {
        let silence = vec![0.0f32; 8000];
        assert!(
            track(&silence, 40, &PitchParams::default())
                .iter()
                .all(|p| !p.voiced)
        );
        let mut s = 12345u64;
        let noise: Vec<f32> = (0..16000)
            .map(|_| {
                s = s
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((s >> 33) as f64 / (1u64 << 31) as f64 - 0.5) as f32
            })
            .collect();
        let p = track(&noise, 95, &PitchParams::default());
        let voiced = p.iter().filter(|p| p.voiced).count();
        assert!(voiced <= 2, "{voiced} of 95 noise frames voiced");
    }
}
