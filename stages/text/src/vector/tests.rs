use std::sync::Arc;

use arrow_array::builder::{BooleanBuilder, Float32Builder, ListBuilder};
use arrow_array::{ArrayRef, Float32Array, Float64Array, Int32Array, StringArray};
use gesture_schemas::{AUDIO_FEATURES, AUDIO_STATS, EMBEDDING_STATS, TEXT_FEATURES};

use super::*;
use gesture_core::columns::{MeanStd, float_list_column, stats_batch};

fn strings(v: &[Option<&str>]) -> ArrayRef {
    Arc::new(StringArray::from(v.to_vec()))
}

/// Two frames: AY of "i" (word 1), then a silence.
fn text(questions: &QuestionSet) -> RecordBatch {
    let mut q = ListBuilder::new(BooleanBuilder::new());
    for p in ["AY", "sp"] {
        q.values()
            .append_slice(questions.answers(phone_index(p).unwrap()));
        q.append(true);
    }
    let mut e = ListBuilder::new(Float32Builder::new());
    for r in 0..2 {
        let v: Vec<f32> = (0..96)
            .map(|d| if r == 0 { d as f32 * 0.01 } else { 0.0 })
            .collect();
        e.values().append_slice(&v);
        e.append(true);
    }
    let mut cols: Vec<ArrayRef> = vec![
        strings(&[Some("r"), Some("r")]),
        strings(&[Some("r_s0000"), Some("r_s0000")]),
        Arc::new(Int32Array::from(vec![0, 1])),
        Arc::new(Float64Array::from(vec![1.0, 1.05])),
        strings(&[Some("AY"), Some("sp")]),
        strings(&[Some("EH"), Some("L")]),
        strings(&[Some("L"), Some("AY")]),
        strings(&[Some("sp"), Some("TH")]),
        strings(&[Some("TH"), Some("IH")]),
        strings(&[Some("M"), Some("B")]),
        strings(&[Some("i"), None]),
        Arc::new(Int32Array::from(vec![Some(1), None])),
        Arc::new(Int32Array::from(vec![Some(1), None])),
        Arc::new(Int32Array::from(vec![Some(0), None])),
        Arc::new(Int32Array::from(vec![Some(1), None])),
    ];
    for p in ["B", "B", "E", "E", "M", "M", "B"] {
        cols.push(strings(&[Some(p), None]));
    }
    cols.push(Arc::new(q.finish()));
    cols.push(Arc::new(e.finish()));
    RecordBatch::try_new(TEXT_FEATURES.schema(), cols).unwrap()
}

fn audio() -> RecordBatch {
    let schema = AUDIO_FEATURES.schema();
    let mfcc: Vec<f32> = (0..2 * 26).map(|i| i as f32).collect();
    let f = |v: [f32; 2]| Arc::new(Float32Array::from(v.to_vec())) as ArrayRef;
    // Stored in the other order: the vectoriser matches rows by sentence and frame.
    let cols: Vec<ArrayRef> = vec![
        strings(&[Some("r"), Some("r")]),
        strings(&[Some("r_s0000"), Some("r_s0000")]),
        Arc::new(Int32Array::from(vec![1, 0])),
        Arc::new(Float64Array::from(vec![1.05, 1.0])),
        Arc::new(float_list_column(&schema, "mfcc", mfcc, 26)),
        f([5.0, 4.6]),
        f([-3.0, -2.0]),
        f([0.1, 0.2]),
        f([0.3, 0.4]),
        f([1.0, 1.0]),
    ];
    RecordBatch::try_new(schema, cols).unwrap()
}

/// Stats whose every dimension has mean `m` and std `s`.
fn stats(schema: arrow_schema::SchemaRef, names: &[(&str, usize)], m: f64, s: f64) -> RecordBatch {
    let dims: Vec<(String, i32)> = names
        .iter()
        .flat_map(|(n, k)| (0..*k).map(move |d| (n.to_string(), d as i32)))
        .collect();
    let mut acc = MeanStd::new(dims.len());
    acc.add(std::iter::repeat_n(m - s, dims.len()));
    acc.add(std::iter::repeat_n(m + s, dims.len()));
    stats_batch(schema, &acc, |d| dims[d].clone()).unwrap()
}

fn vectoriser(groups: &[Group]) -> Vectoriser {
    let audio = stats(
        AUDIO_STATS.schema(),
        &[
            ("mfcc", 26),
            ("log_f0", 1),
            ("energy", 1),
            ("delta_log_f0", 1),
            ("delta_energy", 1),
            ("voiced", 1),
        ],
        1.0,
        4.0,
    );
    let embedding = stats(EMBEDDING_STATS.schema(), &[("embedding", 96)], 0.5, 2.0);
    Vectoriser::new(groups, QuestionSet::builtin(), &audio, &embedding).unwrap()
}

#[test]
fn one_frame_by_hand() {
    let v = vectoriser(&Group::PAPER);
    assert_eq!(v.width(), 41 + 3 + 57 + 164 + 96 + 21 + 30);
    let qs = QuestionSet::builtin();
    let m = v.matrix(&text(&qs), &audio()).unwrap();
    let (row, sil) = (&m[..412], &m[412..]);
    let mut want = vec![0.0f32; 412];
    want[5] = 1.0; // phone=AY
    want[41 + 1] = 1.0; // frame_in_phone=M
    for (i, b) in qs.answers(5).iter().enumerate() {
        want[44 + i] = f32::from(u8::from(*b));
    }
    want[101 + 10] = 1.0; // prev2=EH
    want[142 + 20] = 1.0; // prev=L
    want[183 + 40] = 1.0; // next=sp
    want[224 + 31] = 1.0; // next2=TH
    for d in 0..96 {
        want[265 + d] = (d as f32 * 0.01 - 0.5) / 2.0;
    }
    for (k, b) in [0, 0, 2, 2, 1, 1, 0].into_iter().enumerate() {
        want[361 + 3 * k + b] = 1.0;
    }
    // Frame 0's audio is the second audio row: mfcc 26..52, then 4.6 -2 0.2 0.4.
    for d in 0..26 {
        want[382 + d] = ((26 + d) as f32 - 1.0) / 4.0;
    }
    for (d, x) in [4.6f32, -2.0, 0.2, 0.4].into_iter().enumerate() {
        want[408 + d] = (x - 1.0) / 4.0;
    }
    for (i, (a, b)) in row.iter().zip(&want).enumerate() {
        assert!(
            (a - b).abs() < 1e-6,
            "dim {i} ({}): {a} vs {b}",
            v.layout()[i].name
        );
    }
    assert_eq!(qs.questions[0].name, "Vowel");
    assert_eq!(row[44], 1.0);
    // Silence: no question, word or structure; its embedding is the mean (0).
    assert!(sil[44..101].iter().all(|x| *x == 0.0));
    assert!(sil[265..382].iter().all(|x| *x == 0.0));
    assert_eq!(sil[40], 1.0);
    assert_eq!(sil[41], 1.0);
    // Stress: the syllable's (1) one-hot; none in silence.
    let m = vectoriser(&[Group::Stress])
        .matrix(&text(&qs), &audio())
        .unwrap();
    assert_eq!(m, [0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
    assert_eq!(vectoriser(&Group::ALL).width(), 415);
}

#[test]
fn the_layout_names_every_dimension_once_and_groups_switch_off() {
    let qs = QuestionSet::builtin();
    let all = layout(&Group::PAPER, &qs, 96, 26);
    assert_eq!(all.len(), 412);
    let mut names: Vec<&str> = all.iter().map(|d| d.name.as_str()).collect();
    names.sort_unstable();
    names.dedup();
    assert_eq!(names.len(), 412);
    assert_eq!(all[0].name, "phone=AA");
    assert_eq!(all[381].name, "phrase_in_sentence=E");
    assert_eq!(all[411].name, "delta_energy");
    let text_only: usize = all.iter().filter(|d| d.group != Group::Audio).count();
    assert_eq!(text_only, 382);
    // Order given does not matter; groups left out are gone.
    let v = vectoriser(&[Group::Audio, Group::Phone]);
    assert_eq!(v.width(), 71);
    let m = v.matrix(&text(&qs), &audio()).unwrap();
    assert_eq!(m.len(), 2 * 71);
    assert_eq!(m[5], 1.0);
    let no_embedding: Vec<Group> = Group::PAPER
        .into_iter()
        .filter(|g| *g != Group::Embedding)
        .collect();
    assert_eq!(layout(&no_embedding, &qs, 96, 26).len(), 316);
}

#[test]
fn a_frame_without_audio_is_an_error_naming_it() {
    let v = vectoriser(&Group::ALL);
    let a = audio().slice(0, 1);
    let e = v
        .matrix(&text(&QuestionSet::builtin()), &a)
        .unwrap_err()
        .to_string();
    assert!(e.contains("r_s0000 frame 0"), "{e}");
}
