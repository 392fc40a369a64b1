//! WAV reading: header and size checks, and fast PCM decoding to mono f32.

use std::io::Cursor;

use gesture_core::error::InputError;

/// What ingest records about an audio file.
#[derive(Debug, Clone, PartialEq)]
pub struct WavInfo {
    pub sample_rate: u32,
    pub channels: u16,
    pub bits_per_sample: u16,
    /// "int" or "float".
    pub sample_format: &'static str,
    /// Samples per channel present in the file (and declared by its header).
    pub samples: u64,
}

impl WavInfo {
    pub fn duration_s(&self) -> f64 {
        self.samples as f64 / self.sample_rate as f64
    }
}

/// The `data` chunk's bytes as present in the file (cut short when the file
/// is), and the size its header declares; None when the RIFF chunk list does
/// not lead to one.
fn data_chunk(bytes: &[u8]) -> Option<(&[u8], u64)> {
    if bytes.len() < 12 || &bytes[0..4] != b"RIFF" || &bytes[8..12] != b"WAVE" {
        return None;
    }
    let mut at = 12usize;
    while at + 8 <= bytes.len() {
        let id = &bytes[at..at + 4];
        let size = u32::from_le_bytes(bytes[at + 4..at + 8].try_into().ok()?) as u64;
        let body = at + 8;
        if id == b"data" {
            let end = (body as u64 + size).min(bytes.len() as u64) as usize;
            return Some((&bytes[body..end], size));
        }
        // Chunks are padded to an even size.
        at = body.checked_add(usize::try_from(size + (size & 1)).ok()?)?;
    }
    None
}

/// Read the header with hound, and size the data chunk, so that a truncated
/// or corrupt file is caught here rather than by a later stage.
pub fn probe(bytes: &[u8]) -> Result<WavInfo, InputError> {
    let reader = hound::WavReader::new(Cursor::new(bytes))
        .map_err(|e| InputError::new(format!("not a readable WAV file: {e}")))?;
    let spec = reader.spec();
    if spec.sample_rate == 0 {
        return Err(InputError::at("fmt chunk", "sample rate is 0"));
    }
    let declared = u64::from(reader.duration());
    let channels = u64::from(spec.channels.max(1));
    let block = channels * u64::from(spec.bits_per_sample.div_ceil(8));
    let samples = match data_chunk(bytes) {
        Some((data, _)) => data.len() as u64 / block.max(1),
        // hound found a data chunk our walk did not: count what it can read.
        None => {
            let total = match spec.sample_format {
                hound::SampleFormat::Int => count(reader.into_samples::<i32>()),
                hound::SampleFormat::Float => count(reader.into_samples::<f32>()),
            };
            total / channels
        }
    };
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
        samples: declared.min(samples),
    })
}

/// All samples as f32 in [-1, 1], channels averaged, with the sample rate.
/// PCM is decoded straight from the data chunk (8-bit unsigned, 16/24/32-bit
/// signed, 32-bit float), channels summed as they come: no interleaved copy.
pub fn read_mono(bytes: &[u8]) -> Result<(Vec<f32>, u32), InputError> {
    let info = probe(bytes)?;
    let spec = hound::WavReader::new(Cursor::new(bytes))
        .map_err(|e| InputError::new(format!("not a readable WAV file: {e}")))?
        .spec();
    let channels = usize::from(spec.channels.max(1));
    let width = usize::from(spec.bits_per_sample.div_ceil(8));
    let n = info.samples as usize;
    let Some((data, _)) = data_chunk(bytes) else {
        return Err(InputError::at("data chunk", "no RIFF data chunk found"));
    };
    let data = &data[..n * channels * width];
    let decode: fn(&[u8]) -> f32 = match (spec.sample_format, width) {
        (hound::SampleFormat::Int, 1) => |b| (f32::from(b[0]) - 128.0) / 128.0,
        (hound::SampleFormat::Int, 2) => |b| f32::from(i16::from_le_bytes([b[0], b[1]])) / 32768.0,
        (hound::SampleFormat::Int, 3) => {
            |b| (i32::from_le_bytes([0, b[0], b[1], b[2]]) >> 8) as f32 / 8_388_608.0
        }
        (hound::SampleFormat::Int, 4) => {
            |b| i32::from_le_bytes([b[0], b[1], b[2], b[3]]) as f32 / 2_147_483_648.0
        }
        (hound::SampleFormat::Float, 4) => |b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]),
        _ => {
            return Err(InputError::at(
                "fmt chunk",
                format!("unsupported sample format: {} bits", spec.bits_per_sample),
            ));
        }
    };
    let scale = 1.0 / channels as f32;
    let mono = data
        .chunks_exact(channels * width)
        .map(|frame| frame.chunks_exact(width).map(decode).sum::<f32>() * scale)
        .collect();
    Ok((mono, info.sample_rate))
}

fn count<S: hound::Sample, I: Iterator<Item = hound::Result<S>>>(samples: I) -> u64 {
    // hound stops with an error where the data chunk is cut short.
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
    fn every_pcm_width_and_float_decode_to_the_same_values() {
        let write = |bits: u16, float: bool| {
            let mut buf = Cursor::new(Vec::new());
            let spec = hound::WavSpec {
                channels: 1,
                sample_rate: 8000,
                bits_per_sample: bits,
                sample_format: if float {
                    hound::SampleFormat::Float
                } else {
                    hound::SampleFormat::Int
                },
            };
            let mut w = hound::WavWriter::new(&mut buf, spec).unwrap();
            for v in [0.5f64, -0.25, 0.0] {
                if float {
                    w.write_sample(v as f32).unwrap();
                } else {
                    w.write_sample((v * f64::from(1u32 << (bits - 1))) as i32)
                        .unwrap();
                }
            }
            w.finalize().unwrap();
            buf.into_inner()
        };
        for (bits, float) in [
            (8, false),
            (16, false),
            (24, false),
            (32, false),
            (32, true),
        ] {
            let (x, _) = read_mono(&write(bits, float)).unwrap();
            assert_eq!(x, vec![0.5, -0.25, 0.0], "{bits} bits float={float}");
        }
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
