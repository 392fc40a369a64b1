//! Tests of the sentence rules, one edge case each.

use super::*;
use crate::tables::ingest::{IngestParams, RecordingSource, SourceFile, ingest_recording};
use std::io::Cursor;

fn recordings(transcript_path: &str, transcript: &str, seconds: f64) -> RecordBatch {
    let mut buf = Cursor::new(Vec::new());
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 8000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let mut w = hound::WavWriter::new(&mut buf, spec).unwrap();
    for _ in 0..(seconds * 8000.0) as usize {
        w.write_sample(0i16).unwrap();
    }
    w.finalize().unwrap();
    let audio = buf.into_inner();
    let src = RecordingSource {
        id: "Rec",
        subset: None,
        audio: SourceFile {
            path: "Rec.wav",
            bytes: &audio,
            blake3: "a",
        },
        motion: None,
        transcript: Some(SourceFile {
            path: transcript_path,
            bytes: transcript.as_bytes(),
            blake3: "t",
        }),
    };
    ingest_recording(&src, &IngestParams::default())
        .unwrap()
        .batch
}

fn google(segments: &[&[(&str, f64, f64)]]) -> String {
    let segs: Vec<String> = segments
        .iter()
        .map(|ws| {
            let words: Vec<String> = ws
                .iter()
                .map(|(w, a, b)| {
                    format!(r#"{{"start_time":"{a}s","end_time":"{b}s","word":"{w}"}}"#)
                })
                .collect();
            format!(
                r#"{{"alternatives":[{{"transcript":"","words":[{}]}}]}}"#,
                words.join(",")
            )
        })
        .collect();
    format!("[{}]", segs.join(","))
}

fn texts(b: &RecordBatch) -> Vec<String> {
    let t = b
        .column_by_name("text")
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap();
    (0..t.len()).map(|i| t.value(i).to_string()).collect()
}

#[test]
fn splits_at_segments_and_full_stops_but_not_abbreviations_or_decimals() {
    let j = google(&[
        &[
            ("Mr.", 0.0, 0.3),
            ("Smith", 0.3, 0.6),
            ("paid", 0.6, 0.9),
            ("3.5", 0.9, 1.2),
            ("dollars.", 1.2, 1.6),
            ("Why?", 1.7, 2.0),
            ("Because", 2.0, 2.4),
        ],
        &[],
        &[
            ("J.", 3.0, 3.2),
            ("Doe", 3.2, 3.5),
            ("said", 3.5, 3.8),
            ("'stop!'", 3.8, 4.1),
            ("ok", 4.2, 4.5),
        ],
    ]);
    let out = segment(&recordings("t.json", &j, 5.0), &SegmentParams::default()).unwrap();
    assert_eq!(
        texts(&out.batch),
        [
            "Mr. Smith paid 3.5 dollars.",
            "Why?",
            "Because",
            "J. Doe said 'stop!'",
            "ok"
        ]
    );
    let seg = out
        .batch
        .column_by_name("segment")
        .unwrap()
        .as_any()
        .downcast_ref::<Int32Array>()
        .unwrap()
        .clone();
    assert_eq!(seg.values().to_vec(), vec![0, 0, 0, 2, 2]);
    assert_eq!(out.stats["sentences"], 5.0);
}

#[test]
fn times_and_frames_follow_the_grid() {
    let j = google(&[&[("Hello", 0.4, 0.8), ("world.", 0.8, 1.3)]]);
    let out = segment(&recordings("t.json", &j, 2.0), &SegmentParams::default()).unwrap();
    let b = &out.batch;
    let f = |n: &str| b.column_by_name(n).unwrap().clone();
    assert_eq!(
        f("start_s")
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .value(0),
        0.4
    );
    assert_eq!(
        f("frame_start")
            .as_any()
            .downcast_ref::<Int64Array>()
            .unwrap()
            .value(0),
        8
    );
    assert_eq!(
        f("frame_count")
            .as_any()
            .downcast_ref::<Int32Array>()
            .unwrap()
            .value(0),
        18
    );
    assert_eq!(
        f("sentence_id")
            .as_any()
            .downcast_ref::<StringArray>()
            .unwrap()
            .value(0),
        "Rec_s0000"
    );
}

#[test]
fn bad_times_drop_only_their_sentence_and_keep_the_other_ids() {
    let j = google(&[&[
        ("One.", 0.0, 0.5),
        ("Two", 1.0, 0.7),
        ("two.", 1.0, 1.2),
        ("Three.", 1.3, 1.6),
    ]]);
    let out = segment(
        &recordings("Transcripts/Rec.json", &j, 2.0),
        &SegmentParams::default(),
    )
    .unwrap();
    assert_eq!(texts(&out.batch), ["One.", "Three."]);
    let ids = out
        .batch
        .column_by_name("sentence_id")
        .unwrap()
        .as_any()
        .downcast_ref::<StringArray>()
        .unwrap()
        .clone();
    assert_eq!(ids.value(1), "Rec_s0002");
    assert_eq!(out.issues.len(), 1);
    let e = out.issues[0].error.to_string();
    assert!(
        e.starts_with(
            "Transcripts/Rec.json: [0].alternatives[0].words[1]: word 'Two': ends at 0.7 s"
        ),
        "{e}"
    );
    assert_eq!(out.issues[0].item.as_deref(), Some("Rec_s0001"));
}

#[test]
fn an_untimed_single_sentence_spans_the_audio() {
    let out = segment(
        &recordings("t.txt", "no punctuation here", 3.0),
        &SegmentParams::default(),
    )
    .unwrap();
    let b = &out.batch;
    assert_eq!(b.num_rows(), 1);
    assert_eq!(
        b.column_by_name("end_s")
            .unwrap()
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .value(0),
        3.0
    );
    let out = segment(
        &recordings("t.txt", "Two sentences. Here.", 3.0),
        &SegmentParams::default(),
    )
    .unwrap();
    assert_eq!(out.batch.num_rows(), 2);
    assert!(out.batch.column_by_name("start_s").unwrap().is_null(0));
}

#[test]
fn sentence_end_rule() {
    let p = SegmentParams::default();
    for w in [
        "end.",
        "what?",
        "wow!",
        "(done.)",
        "so...",
        "wait…",
        "\"quote.\"",
    ] {
        assert!(p.ends_sentence(w), "{w}");
    }
    for w in ["Dr.", "e.g.", "J.", "3.5", "word,", "", "A"] {
        assert!(!p.ends_sentence(w), "{w}");
    }
}
