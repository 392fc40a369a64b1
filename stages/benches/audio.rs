//! Audio feature extraction speed on real speech (the Trinity fixture: 20 s,
//! 44.1 kHz stereo), one core. Counters are seconds of audio: divan's
//! items/s is then the real-time factor. Run with `make bench`.

use divan::Bencher;
use divan::counter::ItemsCount;
use gesture_formats::wav;
use gesture_signal::audio::{self, AudioParams, mfcc, pitch};

fn main() {
    divan::main();
}

fn trinity() -> Option<Vec<u8>> {
    let p = gesture_test_support::fixture("bench audio", "trinity-audio/audio3_20sec.wav")?;
    Some(std::fs::read(p).expect("readable fixture"))
}

fn seconds(bytes: &[u8]) -> usize {
    let info = wav::probe(bytes).unwrap();
    info.duration_s().round() as usize
}

/// Everything the stage does per recording: decode, mix down, resample to
/// 16 kHz, MFCC + F0 + energy + deltas at 100 fps, 20 fps averages.
#[divan::bench(sample_count = 20)]
fn full_extraction_44k_stereo(bencher: Bencher) {
    let Some(bytes) = trinity() else { return };
    bencher.counter(ItemsCount::new(seconds(&bytes))).bench(|| {
        let (x, rate) = wav::read_mono(divan::black_box(&bytes)).unwrap();
        let f = audio::features_100(&x, rate, &AudioParams::default()).unwrap();
        (0..f.len().div_ceil(5))
            .map(|k| f.grid_frame(k, 20.0).log_f0)
            .sum::<f32>()
    });
}

#[divan::bench(sample_count = 20)]
fn decode_and_mix_down(bencher: Bencher) {
    let Some(bytes) = trinity() else { return };
    bencher
        .counter(ItemsCount::new(seconds(&bytes)))
        .bench(|| wav::read_mono(divan::black_box(&bytes)).unwrap());
}

#[divan::bench(sample_count = 20)]
fn resample_44k_to_16k(bencher: Bencher) {
    let Some(bytes) = trinity() else { return };
    let (x, rate) = wav::read_mono(&bytes).unwrap();
    bencher
        .counter(ItemsCount::new(seconds(&bytes)))
        .bench(|| audio::resample(divan::black_box(&x), rate, 16000).unwrap());
}

#[divan::bench(sample_count = 20)]
fn mfcc_16k(bencher: Bencher) {
    let Some(bytes) = trinity() else { return };
    let (x, rate) = wav::read_mono(&bytes).unwrap();
    let x = audio::resample(&x, rate, 16000).unwrap();
    let m = mfcc::Mfcc::new(mfcc::MfccParams::default());
    bencher
        .counter(ItemsCount::new(seconds(&bytes)))
        .bench(|| m.compute(divan::black_box(&x)));
}

#[divan::bench(sample_count = 20)]
fn yin_f0_16k(bencher: Bencher) {
    let Some(bytes) = trinity() else { return };
    let (x, rate) = wav::read_mono(&bytes).unwrap();
    let x = audio::resample(&x, rate, 16000).unwrap();
    let frames = x.len() / 160;
    bencher
        .counter(ItemsCount::new(seconds(&bytes)))
        .bench(|| pitch::track(divan::black_box(&x), frames, &pitch::PitchParams::default()));
}
