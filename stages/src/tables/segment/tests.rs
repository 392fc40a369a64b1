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
        listed_split: None,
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

/// Each sentence's (start_s, end_s).
fn spans(b: &RecordBatch) -> Vec<(f64, f64)> {
    let f = |n: &str| {
        b.column_by_name(n)
            .unwrap()
            .as_any()
            .downcast_ref::<Float64Array>()
            .unwrap()
            .clone()
    };
    let (a, z) = (f("start_s"), f("end_s"));
    (0..b.num_rows())
        .map(|r| (a.value(r), z.value(r)))
        .collect()
}

#[test]
fn an_unpunctuated_transcript_is_cut_at_its_pauses() {
    // Pauses of 0.2, 0.4 and 0.3 s: the last two end sentences (pause_s 0.3).
    let j = google(&[&[
        ("so", 0.0, 0.3),
        ("we", 0.5, 0.8),
        ("went", 1.2, 1.5),
        ("there", 1.5, 1.9),
        ("and", 2.2, 2.4),
        ("stayed", 2.4, 2.9),
    ]]);
    let out = segment(&recordings("t.json", &j, 3.0), &SegmentParams::default()).unwrap();
    assert_eq!(texts(&out.batch), ["so we", "went there", "and stayed"]);
    assert_eq!(spans(&out.batch)[1], (1.2, 1.9));
    // One sentence mark anywhere and the paper's rules alone apply.
    let j = google(&[&[
        ("so", 0.0, 0.3),
        ("we", 0.5, 0.8),
        ("went.", 1.2, 1.5),
        ("and", 2.2, 2.4),
        ("stayed", 2.4, 2.9),
    ]]);
    let out = segment(&recordings("t.json", &j, 3.0), &SegmentParams::default()).unwrap();
    assert_eq!(texts(&out.batch), ["so we went.", "and stayed"]);
    // Untimed: no pauses, one sentence over the audio.
    let out = segment(
        &recordings("t.txt", "so we went there and stayed", 3.0),
        &SegmentParams::default(),
    )
    .unwrap();
    assert_eq!(spans(&out.batch), [(0.0, 3.0)]);
}

#[test]
fn an_unpunctuated_sentence_over_the_longest_is_cut_at_its_longest_pause() {
    // 24 words of 0.5 s, 0.1 s apart but 0.25 s before w8 and w18 and 0.2 s
    // before w12: 14.7 s with no pause of 0.3 s.
    let mut words = Vec::new();
    let mut t = 0.0;
    for i in 0..24 {
        t += match i {
            0 => 0.0,
            8 | 18 => 0.25,
            12 => 0.2,
            _ => 0.1,
        };
        words.push((format!("w{i}"), t, t + 0.5));
        t += 0.5;
    }
    let refs: Vec<(&str, f64, f64)> = words.iter().map(|(w, a, b)| (w.as_str(), *a, *b)).collect();
    let j = google(&[&refs]);
    let first_words = |max_sentence_s: f64| -> Vec<String> {
        let p = SegmentParams {
            max_sentence_s,
            ..SegmentParams::default()
        };
        let out = segment(&recordings("t.json", &j, 16.0), &p).unwrap();
        texts(&out.batch)
            .iter()
            .map(|s| s.split(' ').next().unwrap().to_string())
            .collect()
    };
    assert_eq!(first_words(20.0), ["w0"]);
    // Over 10 s: cut once, at the 0.25 s pause nearer the middle word (w8,
    // 4 words from it, against w18's 6), leaving 4.7 and 9.75 s.
    assert_eq!(first_words(10.0), ["w0", "w8"]);
    // 4 s: every piece is cut until none is over 4 s, always at a pause.
    let p = SegmentParams {
        max_sentence_s: 4.0,
        ..SegmentParams::default()
    };
    let out = segment(&recordings("t.json", &j, 16.0), &p).unwrap();
    for (a, b) in spans(&out.batch) {
        assert!(b - a <= 4.0, "{a}-{b}");
    }
    let total: usize = texts(&out.batch).iter().map(|s| s.split(' ').count()).sum();
    assert_eq!(total, 24);
}

#[test]
fn the_pause_keys_at_their_defaults_leave_the_fingerprint_as_before() {
    let json = serde_json::to_string(&SegmentParams::default()).unwrap();
    assert!(
        !json.contains("pause_s") && !json.contains("max_sentence_s"),
        "{json}"
    );
    let p = SegmentParams {
        pause_s: 0.5,
        ..SegmentParams::default()
    };
    assert!(
        serde_json::to_string(&p)
            .unwrap()
            .contains("\"pause_s\":0.5")
    );
    let back: SegmentParams = serde_json::from_str(&json).unwrap();
    assert_eq!(back, SegmentParams::default());
    let bad = SegmentParams {
        max_sentence_s: 0.0,
        ..SegmentParams::default()
    };
    let e = segment(&recordings("t.txt", "a b", 1.0), &bad).unwrap_err();
    assert!(e.to_string().contains("segment.max_sentence_s"), "{e}");
}

/// The real BEAT2 take's MFA TextGrid (199 words, no punctuation, 64 s):
/// sentences of 3-9 s on average, none over 15 s (measured: 10 sentences,
/// mean 5.71 s, 3.47-8.76 s; the paper's Trinity sentences average 5.79 s).
#[test]
fn the_beat2_take_is_cut_into_sentences_of_paper_length() {
    let t = "the_beat2_take_is_cut_into_sentences_of_paper_length";
    let Some(fx) = gesture_test_support::fixtures_with(t, &["beat2-take"]) else {
        return;
    };
    let tg = std::fs::read_to_string(fx.join("beat2-take/2_scott_0_1_1.TextGrid")).unwrap();
    let out = segment(
        &recordings("2_scott_0_1_1.TextGrid", &tg, 64.1),
        &SegmentParams::default(),
    )
    .unwrap();
    let lengths: Vec<f64> = spans(&out.batch).iter().map(|(a, b)| b - a).collect();
    let mean = lengths.iter().sum::<f64>() / lengths.len() as f64;
    let longest = lengths.iter().copied().fold(0.0, f64::max);
    println!(
        "{} sentences, mean {mean:.2} s, {:.2}-{longest:.2} s",
        lengths.len(),
        lengths.iter().copied().fold(f64::MAX, f64::min)
    );
    assert!((3.0..=9.0).contains(&mean), "mean {mean:.2} s");
    assert!(longest <= 15.0, "longest {longest:.2} s");
    let words: usize = texts(&out.batch).iter().map(|s| s.split(' ').count()).sum();
    assert_eq!(words, 199);
}
