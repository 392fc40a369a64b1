//! WAV header and sample check.

use std::io::Cursor;

use crate::error::InputError;

/// What ingest records about an audio file.
#[derive(Debug, Clone, PartialEq)]
pub struct WavInfo {
    pub sample_rate: u32,
    pub channels: u16,
    pub bits_per_sample: u16,
    /// "int" or "float".
    pub sample_format: &'static str,
    /// Samples per channel actually present (checked by reading them all).
    pub samples: u64,
}

impl WavInfo {
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / self.sample_rate as f64
    }
}

/// Read the header and every sample, so that a truncated or corrupt data
/// chunk is caught here rather than by a later stage.
pub fn probe(bytes: &[u8]) -> Result<WavInfo, InputError> {
    let reader = hound::WavReader::new(Cursor::new(bytes))
        .map_err(|e| InputError::new(format!("not a readable WAV file: {e}")))?;
    let spec = reader.spec();
    if spec.sample_rate == 0 {
        return Err(InputError::at("fmt chunk", "sample rate is 0"));
    }
    let declared = reader.duration() as u64;
    let total = match spec.sample_format {
        hound::SampleFormat::Int => count(reader.into_samples::<i32>()),
        hound::SampleFormat::Float => count(reader.into_samples::<f32>()),
    };
    let channels = spec.channels.max(1) as u64;
    let samples = total / channels;
    if samples < declared {
        return Err(InputError::at(
            "data chunk",
            format!(
                "truncated: header declares {declared} samples per channel, file holds {samples}"
            ),
        ));
    }
    if samples == 0 {
        return Err(InputError::at("data chunk", "audio has no samples"));
    }
    Ok(WavInfo {
        sample_rate: spec.sample_rate,
        channels: spec.channels,
        bits_per_sample: spec.bits_per_sample,
        sample_format: match spec.sample_format {
            hound::SampleFormat::Int => "int",
            hound::SampleFormat::Float => "float",
        },
        samples,
    })
}

/// All samples as f32 in [-1, 1], channels averaged, with the sample rate.
pub fn read_mono(bytes: &[u8]) -> Result<(Vec<f32>, u32), InputError> {
    let info = probe(bytes)?;
    let mut reader = hound::WavReader::new(Cursor::new(bytes))
        .map_err(|e| InputError::new(format!("not a readable WAV file: {e}")))?;
    let spec = reader.spec();
    let channels = usize::from(spec.channels.max(1));
    // Channels are summed as samples arrive: no interleaved copy of a long recording.
    let mut mono = Vec::with_capacity(info.samples as usize);
    let mut acc = 0.0f32;
    let mut push = |i: usize, v: f32| {
        acc += v;
        if (i + 1).is_multiple_of(channels) {
            mono.push(acc / channels as f32);
            acc = 0.0;
        }
    };
    match spec.sample_format {
        hound::SampleFormat::Float => {
            for (i, v) in reader.samples::<f32>().map_while(Result::ok).enumerate() {
                push(i, v);
            }
        }
        hound::SampleFormat::Int => {
            let scale = 1.0 / (1u64 << (spec.bits_per_sample - 1)) as f32;
            for (i, v) in reader.samples::<i32>().map_while(Result::ok).enumerate() {
                push(i, v as f32 * scale);
            }
        }
    }
    Ok((mono, info.sample_rate))
}

fn count<S: hound::Sample, I: Iterator<Item = hound::Result<S>>>(samples: I) -> u64 {
    // hound stops with an error where the data chunk is cut short; the caller
    // compares what was read with what the header declares.
    samples.take_while(Result::is_ok).count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wav(samples: &[i16], rate: u32, channels: u16) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        let spec = hound::WavSpec {
            channels,
            sample_rate: rate,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::new(&mut buf, spec).unwrap();
        for &s in samples {
            w.write_sample(s).unwrap();
        }
        w.finalize().unwrap();
        buf.into_inner()
    }

    #[test]
    fn reads_rate_channels_and_duration() {
        let info = probe(&wav(&vec![0; 3200], 16000, 2)).unwrap();
        assert_eq!(
            (info.sample_rate, info.channels, info.samples),
            (16000, 2, 1600)
        );
        assert!((info.duration_s() - 0.1).abs() < 1e-12);
    }

    #[test]
    fn reads_samples_scaled_and_channels_averaged() {
        let (x, rate) = read_mono(&wav(&[16384, -16384, 8192, 8192], 8000, 2)).unwrap();
        assert_eq!(rate, 8000);
        assert_eq!(x, vec![0.0, 0.25]);
    }

    #[test]
    fn truncated_empty_and_garbage_files_are_errors() {
        let full = wav(&vec![7; 1000], 16000, 1);
        let e = probe(&full[..full.len() - 100]).unwrap_err().to_string();
        assert!(e.contains("truncated: header declares 1000"), "{e}");
        assert!(
            probe(&wav(&[], 16000, 1))
                .unwrap_err()
                .to_string()
                .contains("no samples")
        );
        assert!(
            probe(b"")
                .unwrap_err()
                .to_string()
                .contains("not a readable WAV")
        );
        assert!(probe(b"RIFF\x10\0\0\0WAVEjunkjunkjunk").is_err());
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(1000))]
        #[test]
        fn never_panics_on_arbitrary_or_damaged_files(
            bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..200),
            at in 0usize..3244,
            byte in proptest::num::u8::ANY,
        ) {
            let _ = probe(&bytes);
            let mut w = wav(&[1; 1600], 8000, 2);
            let at = at % w.len();
            w[at] = byte;
            let _ = probe(&w);
            let _ = probe(&w[..at]);
        }
    }
}
