//! Audio onsets as librosa 0.11's `onset.onset_detect(y, sr, hop_length)`
//! finds them with its defaults (what the GENEA Leaderboard's beat
//! consistency uses, at 16 kHz and hop 512), ported so that no Python is
//! needed at evaluation time:
//!
//! 1. Power spectrogram: `|STFT|^2`, `n_fft` 2048, a periodic Hann window,
//!    frames centred (the signal zero-padded by `n_fft / 2` on both sides:
//!    librosa's `pad_mode="constant"`), `1 + len / hop` frames.
//! 2. 128 mel bands, Slaney's mel scale and area normalisation (librosa's
//!    `filters.mel` defaults), 0 Hz to `sr / 2`.
//! 3. `power_to_db`: `10 log10(max(S, 1e-10))`, floored at the clip's
//!    maximum minus 80 dB.
//! 4. Onset strength: the mean over bands of the positive first difference
//!    in time (lag 1, no maximum filter), shifted right by
//!    `1 + n_fft / (2 hop)` frames (zeros in front) and cut to the frame count.
//! 5. Normalised to [0, 1] (minus its minimum, over its maximum plus the
//!    smallest normal f32), then librosa's peak picker with
//!    `pre_max = 0.03 sr // hop`, `post_max = 1`, `pre_avg = 0.10 sr // hop`,
//!    `post_avg = 0.10 sr // hop + 1`, `wait = 0.03 sr // hop` (each rounded
//!    up) and `delta = 0.07`.
//!
//! Onset times are `frame * hop / sr`. librosa works in float32 here and
//! this port in float64, so a frame whose onset strength lies within float32
//! rounding of the picker's threshold can go either way; everything else is
//! the same frame (tested against librosa on real speech).

use realfft::RealFftPlanner;

/// The STFT size.
pub const N_FFT: usize = 2048;
/// Mel bands of the onset strength.
pub const N_MELS: usize = 128;
/// The peak picker's margin over the local mean.
const DELTA: f64 = 0.07;

/// Slaney's mel scale (librosa's `hz_to_mel(htk=False)`).
fn hz_to_mel(hz: f64) -> f64 {
    let (f_sp, min_log_hz) = (200.0 / 3.0, 1000.0);
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if hz >= min_log_hz {
        min_log_mel + (hz / min_log_hz).ln() / logstep
    } else {
        hz / f_sp
    }
}

fn mel_to_hz(mel: f64) -> f64 {
    let (f_sp, min_log_hz) = (200.0 / 3.0, 1000.0);
    let min_log_mel = min_log_hz / f_sp;
    let logstep = 6.4f64.ln() / 27.0;
    if mel >= min_log_mel {
        min_log_hz * (logstep * (mel - min_log_mel)).exp()
    } else {
        f_sp * mel
    }
}

/// librosa's `filters.mel(sr, n_fft, n_mels)`: `n_mels` rows of
/// `n_fft / 2 + 1` weights.
pub fn mel_filters(sr: f64, n_fft: usize, n_mels: usize) -> Vec<Vec<f64>> {
    let bins = n_fft / 2 + 1;
    let fft_freqs: Vec<f64> = (0..bins)
        .map(|k| k as f64 * (sr / 2.0) / (bins - 1) as f64)
        .collect();
    let (lo, hi) = (hz_to_mel(0.0), hz_to_mel(sr / 2.0));
    let mel_f: Vec<f64> = (0..n_mels + 2)
        .map(|i| mel_to_hz(lo + (hi - lo) * i as f64 / (n_mels + 1) as f64))
        .collect();
    (0..n_mels)
        .map(|i| {
            let (lower_w, upper_w) = (mel_f[i + 1] - mel_f[i], mel_f[i + 2] - mel_f[i + 1]);
            let enorm = 2.0 / (mel_f[i + 2] - mel_f[i]);
            fft_freqs
                .iter()
                .map(|f| {
                    let lower = (f - mel_f[i]) / lower_w;
                    let upper = (mel_f[i + 2] - f) / upper_w;
                    lower.min(upper).max(0.0) * enorm
                })
                .collect()
        })
        .collect()
}

/// The mel power spectrogram in dB, frames x `N_MELS` (row-major).
fn mel_db(y: &[f32], sr: f64, hop: usize) -> Vec<f64> {
    let frames = 1 + y.len() / hop;
    let half = N_FFT / 2;
    let window: Vec<f64> = (0..N_FFT)
        .map(|n| 0.5 - 0.5 * (2.0 * std::f64::consts::PI * n as f64 / N_FFT as f64).cos())
        .collect();
    let filters = mel_filters(sr, N_FFT, N_MELS);
    // Each filter's non-zero bins, so the product skips the zeros.
    let spans: Vec<(usize, usize)> = filters
        .iter()
        .map(|w| {
            let first = w.iter().position(|&v| v > 0.0).unwrap_or(0);
            let last = w.iter().rposition(|&v| v > 0.0).map_or(0, |l| l + 1);
            (first, last.max(first))
        })
        .collect();
    let fft = RealFftPlanner::<f64>::new().plan_fft_forward(N_FFT);
    let (mut input, mut spectrum) = (fft.make_input_vec(), fft.make_output_vec());
    let mut power = vec![0.0; N_FFT / 2 + 1];
    let mut out = Vec::with_capacity(frames * N_MELS);
    for t in 0..frames {
        for (n, v) in input.iter_mut().enumerate() {
            // Sample t * hop + n - half of the signal, zero outside it.
            let at = (t * hop + n).checked_sub(half).filter(|&i| i < y.len());
            *v = at.map_or(0.0, |i| y[i] as f64 * window[n]);
        }
        fft.process(&mut input, &mut spectrum)
            .expect("buffers sized by the plan");
        for (p, c) in power.iter_mut().zip(&spectrum) {
            *p = c.norm_sqr();
        }
        for (w, &(a, b)) in filters.iter().zip(&spans) {
            let s: f64 = (a..b).map(|k| w[k] * power[k]).sum();
            out.push(10.0 * s.max(1e-10).log10());
        }
    }
    let top = out.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    for v in &mut out {
        *v = v.max(top - 80.0);
    }
    out
}

/// librosa's default onset strength envelope, one value per frame.
pub fn onset_strength(y: &[f32], sr: f64, hop: usize) -> Vec<f64> {
    let db = mel_db(y, sr, hop);
    let frames = db.len() / N_MELS;
    let shift = 1 + N_FFT / (2 * hop);
    (0..frames)
        .map(|t| {
            if t < shift {
                return 0.0;
            }
            // Frame t holds the flux from frame t - shift to t - shift + 1.
            let j = t - shift;
            if j + 1 >= frames {
                return 0.0;
            }
            let (a, b) = (&db[j * N_MELS..(j + 1) * N_MELS], &db[(j + 1) * N_MELS..]);
            a.iter()
                .zip(&b[..N_MELS])
                .map(|(x, y)| (y - x).max(0.0))
                .sum::<f64>()
                / N_MELS as f64
        })
        .collect()
}

/// librosa's `util.peak_pick` (its greedy loop), frame indices of the peaks.
pub fn peak_pick(
    x: &[f64],
    pre_max: usize,
    post_max: usize,
    pre_avg: usize,
    post_avg: usize,
    delta: f64,
    wait: usize,
) -> Vec<usize> {
    let len = x.len();
    let mut peaks = Vec::new();
    if len == 0 {
        return peaks;
    }
    let max_of = |a: usize, b: usize| x[a..b].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let mean_of = |a: usize, b: usize| x[a..b].iter().sum::<f64>() / (b - a) as f64;
    let mut n = 1;
    if x[0] >= max_of(0, post_max.min(len)) && x[0] >= mean_of(0, post_avg.min(len)) + delta {
        peaks.push(0);
        n = wait + 1;
    }
    while n < len {
        let top = max_of(n.saturating_sub(pre_max), (n + post_max).min(len));
        if x[n] != top {
            n += 1;
            continue;
        }
        let avg = mean_of(n.saturating_sub(pre_avg), (n + post_avg).min(len));
        if x[n] < avg + delta {
            n += 1;
            continue;
        }
        peaks.push(n);
        n += wait + 1;
    }
    peaks
}

/// Onset times, s, of mono `y` at `sr` Hz with frames every `hop` samples.
pub fn onset_times(y: &[f32], sr: f64, hop: usize) -> Vec<f64> {
    let mut env = onset_strength(y, sr, hop);
    let min = env.iter().cloned().fold(f64::INFINITY, f64::min);
    for v in &mut env {
        *v -= min;
    }
    let max = env.iter().cloned().fold(0.0, f64::max);
    if max <= 0.0 || env.iter().any(|v| !v.is_finite()) {
        return Vec::new();
    }
    let tiny = f32::MIN_POSITIVE as f64;
    for v in &mut env {
        *v /= max + tiny;
    }
    // librosa's `0.03 * sr // hop`: a float floor division, then rounded up.
    let frames_of = |s: f64| (s * sr / hop as f64).floor() as usize;
    let peaks = peak_pick(
        &env,
        frames_of(0.03),
        1,
        frames_of(0.10),
        frames_of(0.10) + 1,
        DELTA,
        frames_of(0.03),
    );
    peaks
        .into_iter()
        .map(|f| f as f64 * hop as f64 / sr)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn mel_scale_round_trips_and_filters_cover_the_band() {
        for hz in [0.0, 440.0, 1000.0, 4321.0, 8000.0] {
            assert!((mel_to_hz(hz_to_mel(hz)) - hz).abs() < 1e-9);
        }
        let f = mel_filters(16000.0, N_FFT, N_MELS);
        assert_eq!((f.len(), f[0].len()), (N_MELS, N_FFT / 2 + 1));
        assert!(f.iter().all(|w| w.iter().any(|&v| v > 0.0)));
    }

    #[test]
    fn clicks_are_found_where_they_are() {
        // Silence with a decaying noise burst every 0.5 s from 0.25 s.
        let sr = 16000.0;
        let mut rng = gesture_core::rng::Rng::new(3);
        let mut y = vec![0.0f32; 48000];
        let clicks: Vec<f64> = (0..6).map(|k| 0.25 + 0.5 * k as f64).collect();
        for &c in &clicks {
            let at = (c * sr) as usize;
            for i in 0..800 {
                y[at + i] = (rng.normal() * (-(i as f64) / 150.0).exp()) as f32;
            }
        }
        let found = onset_times(&y, sr, 512);
        // Every burst is found, and nothing else (a burst can light two
        // neighbouring frames: the picker waits 0 frames at 16 kHz).
        let hop_s = 512.0 / sr;
        for c in &clicks {
            assert!(
                found.iter().any(|f| (f - c).abs() <= 2.0 * hop_s),
                "{c}: {found:?}"
            );
        }
        for f in &found {
            assert!(
                clicks.iter().any(|c| (f - c).abs() <= 3.0 * hop_s),
                "{f}: {found:?}"
            );
        }
        assert!(onset_times(&[0.0; 4000], sr, 512).is_empty());
    }
}
