//! MFCCs with python_speech_features' conventions (the audio baseline's
//! extractor): pre-emphasis on the whole signal, frames of `winlen` every
//! `winstep` starting at sample 0 (the last one zero-padded), a window
//! (Hamming here; python_speech_features defaults to none), power spectrum
//! `|rfft(frame, nfft)|^2 / nfft`, a triangular mel filterbank from `lowfreq`
//! to `highfreq` with python_speech_features' bin rounding, natural log
//! (floored at f64::EPSILON), orthonormal DCT-II, sinusoidal liftering, and
//! coefficient 0 replaced by the log frame energy (`appendEnergy=True`).

use std::sync::Arc;

use realfft::{RealFftPlanner, RealToComplex};

#[derive(Debug, Clone, PartialEq)]
pub struct MfccParams {
    pub sample_rate: f64,
    pub winlen_s: f64,
    pub winstep_s: f64,
    pub nfft: usize,
    pub nfilt: usize,
    pub numcep: usize,
    pub lowfreq: f64,
    /// None: sample_rate / 2.
    pub highfreq: Option<f64>,
    pub preemph: f64,
    /// 0 disables liftering.
    pub ceplifter: usize,
    pub hamming: bool,
    pub append_energy: bool,
}

impl Default for MfccParams {
    fn default() -> Self {
        Self {
            sample_rate: 16000.0,
            winlen_s: 0.025,
            winstep_s: 0.01,
            nfft: 512,
            nfilt: 26,
            numcep: 26,
            lowfreq: 0.0,
            highfreq: None,
            preemph: 0.97,
            ceplifter: 22,
            hamming: true,
            append_energy: true,
        }
    }
}

fn hz_to_mel(hz: f64) -> f64 {
    2595.0 * (1.0 + hz / 700.0).log10()
}

fn mel_to_hz(mel: f64) -> f64 {
    700.0 * (10f64.powf(mel / 2595.0) - 1.0)
}

/// Frame length and step in samples, as python_speech_features rounds them.
pub fn frame_geometry(p: &MfccParams) -> (usize, usize) {
    (
        (p.winlen_s * p.sample_rate).round() as usize,
        (p.winstep_s * p.sample_rate).round() as usize,
    )
}

/// Number of frames for `n` samples: 1 + ceil((n - len) / step), at least 1.
pub fn frame_count(n: usize, len: usize, step: usize) -> usize {
    if n <= len {
        1
    } else {
        1 + (n - len).div_ceil(step)
    }
}

/// `nfilt` triangles over `nfft / 2 + 1` bins.
pub fn filterbank(p: &MfccParams) -> Vec<Vec<f64>> {
    let high = p.highfreq.unwrap_or(p.sample_rate / 2.0);
    let (lo, hi) = (hz_to_mel(p.lowfreq), hz_to_mel(high));
    let bins: Vec<usize> = (0..p.nfilt + 2)
        .map(|i| {
            let mel = lo + (hi - lo) * i as f64 / (p.nfilt + 1) as f64;
            ((p.nfft + 1) as f64 * mel_to_hz(mel) / p.sample_rate).floor() as usize
        })
        .collect();
    let width = p.nfft / 2 + 1;
    (0..p.nfilt)
        .map(|j| {
            let mut f = vec![0.0; width];
            let (a, b, c) = (bins[j], bins[j + 1], bins[j + 2]);
            for (i, v) in f.iter_mut().enumerate().take(b.min(width)).skip(a) {
                *v = (i - a) as f64 / (b - a) as f64;
            }
            for (i, v) in f.iter_mut().enumerate().take(c.min(width)).skip(b) {
                *v = (c - i) as f64 / (c - b) as f64;
            }
            f
        })
        .collect()
}

/// A reusable MFCC extractor (FFT plan, window, filterbank, DCT matrix).
pub struct Mfcc {
    p: MfccParams,
    len: usize,
    step: usize,
    fft: Arc<dyn RealToComplex<f64>>,
    window: Vec<f64>,
    /// Each filter as (first bin, weights of its nonzero span).
    fbank: Vec<(usize, Vec<f64>)>,
    dct: Vec<Vec<f64>>,
    lifter: Vec<f64>,
}

impl Mfcc {
    pub fn new(p: MfccParams) -> Self {
        let (len, step) = frame_geometry(&p);
        let fft = RealFftPlanner::<f64>::new().plan_fft_forward(p.nfft);
        let window = (0..len)
            .map(|n| {
                if p.hamming && len > 1 {
                    0.54 - 0.46 * (2.0 * std::f64::consts::PI * n as f64 / (len - 1) as f64).cos()
                } else {
                    1.0
                }
            })
            .collect();
        let fbank = filterbank(&p)
            .into_iter()
            .map(|f| {
                let first = f.iter().position(|&w| w > 0.0).unwrap_or(0);
                let last = f.iter().rposition(|&w| w > 0.0).map_or(first, |l| l + 1);
                (first, f[first..last].to_vec())
            })
            .collect();
        let n = p.nfilt as f64;
        let dct = (0..p.numcep)
            .map(|k| {
                let scale = if k == 0 {
                    (1.0 / n).sqrt()
                } else {
                    (2.0 / n).sqrt()
                };
                (0..p.nfilt)
                    .map(|i| {
                        scale
                            * (std::f64::consts::PI * k as f64 * (2 * i + 1) as f64 / (2.0 * n))
                                .cos()
                    })
                    .collect()
            })
            .collect();
        let l = p.ceplifter as f64;
        let lifter = (0..p.numcep)
            .map(|k| {
                if p.ceplifter > 0 {
                    1.0 + l / 2.0 * (std::f64::consts::PI * k as f64 / l).sin()
                } else {
                    1.0
                }
            })
            .collect();
        Self {
            p,
            len,
            step,
            fft,
            window,
            fbank,
            dct,
            lifter,
        }
    }

    pub fn geometry(&self) -> (usize, usize) {
        (self.len, self.step)
    }

    /// MFCCs of every frame of `signal`, frame-major (`frames x numcep`).
    pub fn compute(&self, signal: &[f32]) -> Vec<f64> {
        let n = signal.len();
        let frames = frame_count(n, self.len, self.step);
        let mut emph = Vec::with_capacity((frames - 1) * self.step + self.len);
        for i in 0..n {
            let prev = if i == 0 {
                0.0
            } else {
                f64::from(signal[i - 1])
            };
            emph.push(f64::from(signal[i]) - self.p.preemph * prev);
        }
        emph.resize((frames - 1) * self.step + self.len, 0.0);
        let mut input = self.fft.make_input_vec();
        let mut spectrum = self.fft.make_output_vec();
        let mut power = vec![0.0; self.p.nfft / 2 + 1];
        let mut logmel = vec![0.0; self.p.nfilt];
        let mut out = Vec::with_capacity(frames * self.p.numcep);
        for f in 0..frames {
            let frame = &emph[f * self.step..f * self.step + self.len];
            input.iter_mut().for_each(|x| *x = 0.0);
            // python_speech_features truncates frames longer than nfft.
            for (i, (x, w)) in frame.iter().zip(&self.window).take(self.p.nfft).enumerate() {
                input[i] = x * w;
            }
            self.fft
                .process(&mut input, &mut spectrum)
                .expect("fft sizes match");
            for (p, c) in power.iter_mut().zip(&spectrum) {
                *p = c.norm_sqr() / self.p.nfft as f64;
            }
            let energy = power.iter().sum::<f64>().max(f64::EPSILON);
            for (m, (first, w)) in logmel.iter_mut().zip(&self.fbank) {
                *m = w
                    .iter()
                    .zip(&power[*first..])
                    .map(|(a, b)| a * b)
                    .sum::<f64>()
                    .max(f64::EPSILON)
                    .ln();
            }
            for (k, (row, lift)) in self.dct.iter().zip(&self.lifter).enumerate() {
                let c = if k == 0 && self.p.append_energy {
                    energy.ln()
                } else {
                    row.iter().zip(&logmel).map(|(a, b)| a * b).sum::<f64>() * lift
                };
                out.push(c);
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same MFCC pipeline written out directly: naive DFT, explicit loops.
    fn reference(signal: &[f32], p: &MfccParams) -> Vec<Vec<f64>> {
        let (len, step) = frame_geometry(p);
        let n = signal.len();
        let frames = frame_count(n, len, step);
        let mut x: Vec<f64> = (0..n)
            .map(|i| {
                f64::from(signal[i])
                    - if i > 0 {
                        p.preemph * f64::from(signal[i - 1])
                    } else {
                        0.0
                    }
            })
            .collect();
        x.resize((frames - 1) * step + len, 0.0);
        let fb = filterbank(p);
        (0..frames)
            .map(|f| {
                let fr: Vec<f64> = (0..len)
                    .map(|i| {
                        x[f * step + i]
                            * (0.54
                                - 0.46
                                    * (2.0 * std::f64::consts::PI * i as f64 / (len - 1) as f64)
                                        .cos())
                    })
                    .collect();
                let pow: Vec<f64> = (0..=p.nfft / 2)
                    .map(|k| {
                        let (mut re, mut im) = (0.0, 0.0);
                        for (i, v) in fr.iter().enumerate() {
                            let a = -2.0 * std::f64::consts::PI * (k * i) as f64 / p.nfft as f64;
                            re += v * a.cos();
                            im += v * a.sin();
                        }
                        (re * re + im * im) / p.nfft as f64
                    })
                    .collect();
                let e: f64 = pow.iter().sum();
                let lm: Vec<f64> = fb
                    .iter()
                    .map(|t| t.iter().zip(&pow).map(|(a, b)| a * b).sum::<f64>().ln())
                    .collect();
                (0..p.numcep)
                    .map(|k| {
                        if k == 0 {
                            return e.ln();
                        }
                        let s: f64 = lm
                            .iter()
                            .enumerate()
                            .map(|(i, v)| {
                                v * (std::f64::consts::PI * k as f64 * (2 * i + 1) as f64
                                    / (2.0 * p.nfilt as f64))
                                    .cos()
                            })
                            .sum();
                        s * (2.0 / p.nfilt as f64).sqrt()
                            * (1.0 + 11.0 * (std::f64::consts::PI * k as f64 / 22.0).sin())
                    })
                    .collect()
            })
            .collect()
    }

    #[test]
    fn matches_a_direct_computation_on_a_known_signal() {
        let p = MfccParams::default();
        // Two tones plus a little deterministic noise, 0.1 s at 16 kHz.
        let sig: Vec<f32> = (0..1600)
            .map(|i| {
                let t = i as f64 / 16000.0;
                (0.5 * (2.0 * std::f64::consts::PI * 220.0 * t).sin()
                    + 0.2 * (2.0 * std::f64::consts::PI * 1800.0 * t).sin()
                    + 0.01 * ((i * 7919 % 101) as f64 / 101.0 - 0.5)) as f32
            })
            .collect();
        let got = Mfcc::new(p.clone()).compute(&sig);
        let want = reference(&sig, &p);
        assert_eq!(got.len(), want.len() * 26);
        assert_eq!(want.len(), 1 + (1600 - 400usize).div_ceil(160));
        for (f, row) in want.iter().enumerate() {
            for (k, w) in row.iter().enumerate() {
                let g = got[f * 26 + k];
                assert!(
                    (g - w).abs() < 1e-8 * w.abs().max(1.0),
                    "frame {f} coef {k}: {g} vs {w}"
                );
            }
        }
    }

    #[test]
    fn filterbank_triangles_peak_at_one_and_cover_the_band() {
        let fb = filterbank(&MfccParams::default());
        assert_eq!(fb.len(), 26);
        for t in &fb {
            let peak = t.iter().cloned().fold(0.0, f64::max);
            assert!((peak - 1.0).abs() < 1e-12);
        }
        assert!(fb[25].iter().rposition(|&v| v > 0.0).unwrap() >= 250);
    }
}
