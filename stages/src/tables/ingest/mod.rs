//! Stage `ingest`: corpus files -> table `recordings`.
//!
//! For one recording it checks the audio (header and every sample), parses
//! the motion (a BVH's hierarchy and every frame, or an SMPL `.npz`'s
//! arrays) and the transcript, compares audio and
//! motion durations, assigns the split, and validates the transcript's word
//! times against each other and the audio. Bad times do not fail the
//! recording: the word carries a `time_error` and the segment stage drops the
//! sentence that holds it.

mod layout;
mod split;

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::builder::{
    Float64Builder, Int32Builder, ListBuilder, StringBuilder, StructBuilder,
};
use arrow_array::{ArrayRef, Float64Array, Int32Array, Int64Array, StringArray};
use arrow_schema::{DataType, Fields};
use gesture_schemas::RECORDINGS;
use serde::{Deserialize, Serialize};

pub use layout::{BEAT2_SPLIT, Discovery, Layout, RecordingFiles, discover, subset_of};
pub use split::{SplitRules, parse_split_csv};

use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;
use gesture_formats::transcript::{self, Transcript};
use gesture_formats::wav;
use gesture_motion::source::SourceMotion;

/// Version of the ingest code; bump when its output changes for the same input.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct IngestParams {
    /// Largest |motion duration - audio duration| that passes without a warning, s.
    pub duration_tolerance_s: f64,
    /// How far past the end of the audio a word may end before its times count as wrong, s.
    pub word_time_tolerance_s: f64,
    pub split: SplitRules,
}

impl Default for IngestParams {
    fn default() -> Self {
        Self {
            duration_tolerance_s: 0.5,
            word_time_tolerance_s: 0.5,
            split: SplitRules::default(),
        }
    }
}

/// One input file, read by the caller.
#[derive(Debug, Clone, Copy)]
pub struct SourceFile<'a> {
    /// Path relative to the corpus folder.
    pub path: &'a str,
    pub bytes: &'a [u8],
    /// blake3 of `bytes`, hex.
    pub blake3: &'a str,
}

#[derive(Debug, Clone, Copy)]
pub struct RecordingSource<'a> {
    pub id: &'a str,
    pub subset: Option<&'a str>,
    /// The split a layout's split file lists for the recording (BEAT2's
    /// `train_test_split.csv`); None: the [`SplitRules`] decide.
    pub listed_split: Option<&'a str>,
    pub audio: SourceFile<'a>,
    pub motion: Option<SourceFile<'a>>,
    pub transcript: Option<SourceFile<'a>>,
}

struct MotionInfo {
    fps: f64,
    frames: usize,
    joints: usize,
    channels: usize,
}

/// Ingest one recording into a one-row `recordings` batch.
pub fn ingest_recording(
    src: &RecordingSource<'_>,
    params: &IngestParams,
) -> Result<ShardOutput, InputError> {
    let transcript = src
        .transcript
        .map(|t| transcript::parse(t.path, t.bytes))
        .transpose()?;
    ingest_parsed(src, transcript.as_ref(), params)
}

/// [`ingest_recording`] with the transcript already parsed (or made, as
/// `gesture synthesize` makes one from a first alignment); `src.transcript`
/// only names its file.
pub fn ingest_parsed(
    src: &RecordingSource<'_>,
    transcript: Option<&Transcript>,
    params: &IngestParams,
) -> Result<ShardOutput, InputError> {
    let audio = wav::probe(src.audio.bytes).map_err(|e| e.in_file(src.audio.path))?;
    let motion = src
        .motion
        .map(|m| {
            let b = SourceMotion::parse(m.path, m.bytes)?;
            Ok::<_, InputError>(MotionInfo {
                fps: b.fps(),
                frames: b.frames(),
                joints: b.joints(),
                channels: b.values_per_frame(),
            })
        })
        .transpose()?;

    let mut issues = Vec::new();
    let audio_s = audio.duration_s();
    let motion_s = motion.as_ref().map(|m| m.frames as f64 / m.fps);
    let mismatch = motion_s.map(|m| m - audio_s);
    if let (Some(d), Some(m)) = (mismatch, src.motion)
        && d.abs() > params.duration_tolerance_s
    {
        issues.push(Issue::warning(
            InputError::new(format!(
                "motion lasts {:.3} s, audio {audio_s:.3} s: they differ by {d:+.3} s, more than \
                 ingest.duration_tolerance_s = {} s; kept as they are (not truncated)",
                audio_s + d,
                params.duration_tolerance_s
            ))
            .in_file(m.path),
        ));
    }
    let time_errors = transcript
        .map(|t| word_time_errors(t, audio_s, params.word_time_tolerance_s))
        .unwrap_or_default();

    let split = src
        .listed_split
        .unwrap_or_else(|| params.split.assign(src.id, src.subset));
    let batch = recording_batch(
        src,
        &audio,
        motion.as_ref(),
        mismatch,
        transcript,
        &time_errors,
        split,
    )?;
    let mut stats = BTreeMap::new();
    stats.insert("recordings".into(), 1.0);
    stats.insert("audio_s".into(), audio_s);
    stats.insert("with_motion".into(), f64::from(u8::from(motion.is_some())));
    stats.insert("motion_s".into(), motion_s.unwrap_or(0.0));
    stats.insert(
        "with_transcript".into(),
        f64::from(u8::from(transcript.is_some())),
    );
    stats.insert(
        "words".into(),
        transcript.map_or(0, |t| t.words().count()) as f64,
    );
    Ok(ShardOutput::new(batch, issues, stats))
}

/// Human summary of the stage's stats, summed over shards.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    format!(
        "{} recordings, {:.1} min of audio; {} with motion ({:.1} min), {} with transcripts ({} words)",
        get("recordings"),
        get("audio_s") / 60.0,
        get("with_motion"),
        get("motion_s") / 60.0,
        get("with_transcript"),
        get("words")
    )
}

/// Why each timed word's times cannot be used (None when they are fine), in
/// transcript order. Rules: start >= 0, end >= start, start no earlier than
/// the previous good word's end (1 ms slack), end within the audio plus
/// `tolerance_s`.
fn word_time_errors(t: &Transcript, audio_s: f64, tolerance_s: f64) -> Vec<Option<String>> {
    const SLACK_S: f64 = 1e-3;
    let mut prev_end = f64::NEG_INFINITY;
    t.words()
        .map(|w| {
            let (Some(s), Some(e)) = (w.start_s, w.end_s) else {
                return None;
            };
            let problem = if s < 0.0 {
                Some(format!("negative start time {s} s"))
            } else if e < s {
                Some(format!("ends at {e} s, before it starts ({s} s)"))
            } else if s < prev_end - SLACK_S {
                Some(format!(
                    "starts at {s} s, before the previous word ends ({prev_end} s): overlapping or out-of-order times"
                ))
            } else if e > audio_s + tolerance_s {
                Some(format!("ends at {e} s, after the audio ends ({audio_s:.3} s)"))
            } else {
                None
            };
            match problem {
                None => {
                    prev_end = e;
                    None
                }
                Some(p) => Some(format!("{}: word '{}': {p}", w.location, w.word)),
            }
        })
        .collect()
}

fn recording_batch(
    src: &RecordingSource<'_>,
    audio: &wav::WavInfo,
    motion: Option<&MotionInfo>,
    mismatch: Option<f64>,
    transcript: Option<&Transcript>,
    time_errors: &[Option<String>],
    split: &str,
) -> Result<RecordBatch, InputError> {
    let schema = RECORDINGS.schema();
    let s = |v: Option<&str>| Arc::new(StringArray::from(vec![v])) as ArrayRef;
    let f = |v: Option<f64>| Arc::new(Float64Array::from(vec![v])) as ArrayRef;
    let i32a = |v: Option<i32>| Arc::new(Int32Array::from(vec![v])) as ArrayRef;
    let i64a = |v: Option<i64>| Arc::new(Int64Array::from(vec![v])) as ArrayRef;
    let words = words_column(
        schema.field_with_name("words").expect("schema").data_type(),
        transcript,
        time_errors,
    );
    let columns: Vec<ArrayRef> = vec![
        s(Some(src.id)),
        s(src.subset),
        s(Some(split)),
        s(Some(src.audio.path)),
        s(Some(src.audio.blake3)),
        i64a(Some(src.audio.bytes.len() as i64)),
        i32a(Some(audio.sample_rate as i32)),
        i32a(Some(i32::from(audio.channels))),
        s(Some(audio.sample_format)),
        i32a(Some(i32::from(audio.bits_per_sample))),
        i64a(Some(audio.samples as i64)),
        f(Some(audio.duration_s())),
        s(src.motion.map(|m| m.path)),
        s(src.motion.map(|m| m.blake3)),
        f(motion.map(|m| m.fps)),
        i64a(motion.map(|m| m.frames as i64)),
        i32a(motion.map(|m| m.joints as i32)),
        i32a(motion.map(|m| m.channels as i32)),
        f(motion.map(|m| m.frames as f64 / m.fps)),
        f(mismatch),
        s(src.transcript.map(|t| t.path)),
        s(src.transcript.map(|t| t.blake3)),
        s(transcript.map(|t| t.format.as_str())),
        i32a(transcript.map(|t| t.segments.len() as i32)),
        words,
    ];
    RecordBatch::try_new(schema, columns)
        .map_err(|e| InputError::new(format!("internal: recordings batch: {e}")))
}

fn words_column(
    list_type: &DataType,
    transcript: Option<&Transcript>,
    time_errors: &[Option<String>],
) -> ArrayRef {
    let DataType::List(item) = list_type else {
        unreachable!("words is a list")
    };
    let DataType::Struct(fields) = item.data_type() else {
        unreachable!("of structs")
    };
    let fields: Fields = fields.clone();
    let mut b = ListBuilder::new(StructBuilder::from_fields(fields, 0)).with_field(item.clone());
    match transcript {
        None => b.append_null(),
        Some(t) => {
            let mut k = 0;
            for (seg, segment) in t.segments.iter().enumerate() {
                for w in &segment.words {
                    let sb = b.values();
                    sb.field_builder::<Int32Builder>(0)
                        .expect("segment")
                        .append_value(seg as i32);
                    sb.field_builder::<StringBuilder>(1)
                        .expect("word")
                        .append_value(&w.word);
                    sb.field_builder::<Float64Builder>(2)
                        .expect("start")
                        .append_option(w.start_s);
                    sb.field_builder::<Float64Builder>(3)
                        .expect("end")
                        .append_option(w.end_s);
                    sb.field_builder::<StringBuilder>(4)
                        .expect("time_error")
                        .append_option(time_errors.get(k).cloned().flatten());
                    sb.append(true);
                    k += 1;
                }
            }
            b.append(true);
        }
    }
    Arc::new(b.finish())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Cursor;

    fn wav_bytes(seconds: f64) -> Vec<u8> {
        let mut buf = Cursor::new(Vec::new());
        let spec = hound::WavSpec {
            channels: 1,
            sample_rate: 16000,
            bits_per_sample: 16,
            sample_format: hound::SampleFormat::Int,
        };
        let mut w = hound::WavWriter::new(&mut buf, spec).unwrap();
        for i in 0..(seconds * 16000.0) as usize {
            w.write_sample(((i as f64 * 0.05).sin() * 1000.0) as i16)
                .unwrap();
        }
        w.finalize().unwrap();
        buf.into_inner()
    }

    fn bvh_text(frames: usize, frame_time: f64) -> String {
        let mut s = format!(
            "HIERARCHY\nROOT Hips\n{{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n End Site\n {{\n OFFSET 0 1 0\n }}\n}}\nMOTION\nFrames: {frames}\nFrame Time: {frame_time}\n"
        );
        for _ in 0..frames {
            s.push_str("0 0 0 0 0 0\n");
        }
        s
    }

    fn run(
        audio: &[u8],
        bvh: Option<&str>,
        transcript: Option<(&str, &str)>,
    ) -> Result<ShardOutput, InputError> {
        let src = RecordingSource {
            id: "Recording_002",
            subset: None,
            listed_split: None,
            audio: SourceFile {
                path: "Audio/Recording_002.wav",
                bytes: audio,
                blake3: "aa",
            },
            motion: bvh.map(|b| SourceFile {
                path: "Motion/Recording_002.bvh",
                bytes: b.as_bytes(),
                blake3: "bb",
            }),
            transcript: transcript.map(|(p, t)| SourceFile {
                path: p,
                bytes: t.as_bytes(),
                blake3: "cc",
            }),
        };
        ingest_recording(&src, &IngestParams::default())
    }

    #[test]
    fn one_row_with_headers_and_words() {
        let out = run(
            &wav_bytes(2.0),
            Some(&bvh_text(120, 1.0 / 60.0)),
            Some((
                "Transcripts/Recording_002.tsv",
                "0.1 0.5 Hello\n0.5 1.0 world.\n",
            )),
        )
        .unwrap();
        let b = &out.batch;
        assert_eq!(b.num_rows(), 1);
        let col = |n: &str| b.column(b.schema().index_of(n).unwrap()).clone();
        let dur = col("audio_duration_s");
        assert_eq!(
            dur.as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .value(0),
            2.0
        );
        let fps = col("motion_fps");
        assert!(
            (fps.as_any()
                .downcast_ref::<Float64Array>()
                .unwrap()
                .value(0)
                - 60.0)
                .abs()
                < 1e-9
        );
        let split = col("split");
        assert_eq!(
            split
                .as_any()
                .downcast_ref::<StringArray>()
                .unwrap()
                .value(0),
            "train"
        );
        assert!(out.issues.is_empty());
        assert_eq!(out.stats["words"], 2.0);
    }

    #[test]
    fn duration_mismatch_is_a_warning_not_a_truncation() {
        let out = run(&wav_bytes(1.0), Some(&bvh_text(120, 1.0 / 60.0)), None).unwrap();
        assert_eq!(out.issues.len(), 1);
        assert!(
            out.issues[0]
                .error
                .to_string()
                .contains("differ by +1.000 s"),
            "{:?}",
            out.issues
        );
        let b = &out.batch;
        let frames = b.column(b.schema().index_of("motion_frames").unwrap());
        assert_eq!(
            frames
                .as_any()
                .downcast_ref::<Int64Array>()
                .unwrap()
                .value(0),
            120
        );
    }

    #[test]
    fn bad_files_fail_with_their_name() {
        let e = run(b"not a wav", None, None).unwrap_err();
        assert_eq!(e.file.as_deref(), Some("Audio/Recording_002.wav"));
        let bvh = bvh_text(10, 0.05);
        let e = run(&wav_bytes(0.5), Some(&bvh[..bvh.len() - 12]), None).unwrap_err();
        assert_eq!(e.file.as_deref(), Some("Motion/Recording_002.bvh"));
        assert!(e.message.contains("truncated"));
        let e = run(
            &wav_bytes(0.5),
            None,
            Some(("Transcripts/Recording_002.json", "[{")),
        )
        .unwrap_err();
        assert_eq!(e.file.as_deref(), Some("Transcripts/Recording_002.json"));
    }

    #[test]
    fn bad_word_times_are_flagged_on_the_word() {
        let t = Transcript {
            format: gesture_formats::transcript::TranscriptFormat::Tsv,
            segments: vec![gesture_formats::transcript::Segment {
                words: [(0.0, 1.0), (0.5, 1.5), (1.0, 0.9), (1.2, 1.4), (2.0, 9.0)]
                    .iter()
                    .enumerate()
                    .map(|(i, &(s, e))| gesture_formats::transcript::Word {
                        word: format!("w{i}"),
                        start_s: Some(s),
                        end_s: Some(e),
                        location: format!("line {}", i + 1),
                    })
                    .collect(),
            }],
        };
        let errs = word_time_errors(&t, 3.0, 0.5);
        assert!(errs[0].is_none());
        assert!(errs[1].as_ref().unwrap().contains("overlapping"));
        assert!(
            errs[2]
                .as_ref()
                .unwrap()
                .starts_with("line 3: word 'w2': ends at 0.9 s")
        );
        assert!(errs[3].is_none());
        assert!(errs[4].as_ref().unwrap().contains("after the audio ends"));
    }
}
