//! Stage `text_features`: sentences + alignments + word_embeddings -> table
//! `text_features`, the per-frame linguistic features of every aligned
//! sentence (definitions in [`gesture_text::features`]).

use std::collections::{BTreeMap, HashMap};
use std::sync::Arc;

use arrow_array::ArrayRef;
use arrow_array::RecordBatch;
use arrow_array::builder::{
    BooleanBuilder, Float32Builder, Float64Builder, Int32Builder, ListBuilder, StringBuilder,
};
use gesture_schemas::TEXT_FEATURES;
use serde::{Deserialize, Serialize};

use crate::tables::segment::{sentence_frames, sentence_words};
use gesture_core::columns::float_list;
use gesture_core::error::InputError;
use gesture_core::output::ShardOutput;
use gesture_embed::WIDTH;
use gesture_lexicon::PHONES;
use gesture_lexicon::alignment;
use gesture_text::features::{SentenceText, sentence_frames as frames_of};
use gesture_text::questions::QuestionSet;

/// Version of the text feature code; bump when its output changes for the same input.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TextFeaturesParams {
    /// A pause between two words at least this long starts a new phrase, s.
    pub phrase_pause_s: f64,
}

impl Default for TextFeaturesParams {
    fn default() -> Self {
        Self {
            phrase_pause_s: 0.15,
        }
    }
}

/// Column builders of the table.
struct Rows {
    recording: StringBuilder,
    sentence: StringBuilder,
    frame: Int32Builder,
    time: Float64Builder,
    phone: StringBuilder,
    context: [StringBuilder; 4],
    frame_in_phone: StringBuilder,
    word: StringBuilder,
    word_index: Int32Builder,
    syllable: Int32Builder,
    phrase: Int32Builder,
    stress: Int32Builder,
    positions: [StringBuilder; 7],
    questions: ListBuilder<BooleanBuilder>,
    embedding: ListBuilder<Float32Builder>,
}

impl Rows {
    fn new() -> Self {
        Self {
            recording: StringBuilder::new(),
            sentence: StringBuilder::new(),
            frame: Int32Builder::new(),
            time: Float64Builder::new(),
            phone: StringBuilder::new(),
            context: std::array::from_fn(|_| StringBuilder::new()),
            frame_in_phone: StringBuilder::new(),
            word: StringBuilder::new(),
            word_index: Int32Builder::new(),
            syllable: Int32Builder::new(),
            phrase: Int32Builder::new(),
            stress: Int32Builder::new(),
            positions: std::array::from_fn(|_| StringBuilder::new()),
            questions: ListBuilder::new(BooleanBuilder::new()),
            embedding: ListBuilder::new(Float32Builder::new()),
        }
    }

    fn finish(mut self) -> Result<RecordBatch, InputError> {
        let mut columns: Vec<ArrayRef> = vec![
            Arc::new(self.recording.finish()),
            Arc::new(self.sentence.finish()),
            Arc::new(self.frame.finish()),
            Arc::new(self.time.finish()),
            Arc::new(self.phone.finish()),
        ];
        columns.extend(
            self.context
                .iter_mut()
                .map(|c| Arc::new(c.finish()) as ArrayRef),
        );
        columns.push(Arc::new(self.frame_in_phone.finish()));
        columns.push(Arc::new(self.word.finish()));
        columns.push(Arc::new(self.word_index.finish()));
        columns.push(Arc::new(self.syllable.finish()));
        columns.push(Arc::new(self.phrase.finish()));
        columns.push(Arc::new(self.stress.finish()));
        columns.extend(
            self.positions
                .iter_mut()
                .map(|c| Arc::new(c.finish()) as ArrayRef),
        );
        columns.push(Arc::new(self.questions.finish()));
        columns.push(Arc::new(self.embedding.finish()));
        RecordBatch::try_new(TEXT_FEATURES.schema(), columns)
            .map_err(|e| InputError::new(format!("internal: text_features batch: {e}")))
    }
}

/// The text features of every aligned sentence of one recording.
pub fn text_features(
    sentences: &RecordBatch,
    alignments: &RecordBatch,
    embeddings: &RecordBatch,
    questions: &QuestionSet,
    p: &TextFeaturesParams,
) -> Result<ShardOutput, InputError> {
    if !(p.phrase_pause_s.is_finite() && p.phrase_pause_s > 0.0) {
        return Err(InputError::at(
            "text_features.phrase_pause_s",
            format!("must be > 0, got {}", p.phrase_pause_s),
        ));
    }
    let frames = sentence_frames(sentences)?;
    let written = sentence_words(sentences)?;
    let aligned: HashMap<String, alignment::SentenceAlignment> = alignment::from_table(alignments)?
        .into_iter()
        .map(|s| (s.sentence_id.clone(), s))
        .collect();
    let vectors = Embeddings::of(embeddings)?;
    let zeros = vec![0.0f32; vectors.width];
    let mut rows = Rows::new();
    let mut stats: BTreeMap<String, f64> = BTreeMap::new();
    let mut add = |k: &str, v: f64| *stats.entry(k.to_string()).or_insert(0.0) += v;
    for (s, w) in frames.iter().zip(&written) {
        let Some((first, count)) = s.frames else {
            continue;
        };
        let Some(a) = aligned.get(&s.sentence_id) else {
            add("unaligned", 1.0);
            continue;
        };
        let text = SentenceText {
            first_frame: first,
            frames: count.max(0) as usize,
            fps: s.fps,
            words: &a.words,
            phones: &a.phones,
            written: &w.words,
        };
        let feats = frames_of(&text, p.phrase_pause_s)
            .map_err(|e| InputError::at(format!("alignments of {}", s.sentence_id), e))?;
        add("sentences", 1.0);
        add("frames", feats.len() as f64);
        add(
            "phrases",
            feats
                .iter()
                .filter_map(|f| f.phrase)
                .max()
                .map_or(0.0, |p| p as f64 + 1.0),
        );
        for (k, f) in feats.iter().enumerate() {
            rows.recording.append_value(&s.recording_id);
            rows.sentence.append_value(&s.sentence_id);
            rows.frame.append_value(k as i32);
            rows.time.append_value((first + k as i64) as f64 / s.fps);
            rows.phone.append_value(PHONES[f.phone]);
            for (b, c) in rows.context.iter_mut().zip(f.context) {
                b.append_value(PHONES[c]);
            }
            rows.frame_in_phone.append_value(f.in_phone.as_str());
            rows.word
                .append_option(f.word_row.map(|w| a.words[w].label.as_str()));
            rows.word_index.append_option(f.token);
            rows.syllable.append_option(f.syllable.map(|x| x as i32));
            rows.phrase.append_option(f.phrase.map(|x| x as i32));
            rows.stress.append_option(f.stress);
            for (i, b) in rows.positions.iter_mut().enumerate() {
                b.append_option(f.positions.map(|ps| ps[i].as_str()));
            }
            rows.questions
                .values()
                .append_slice(questions.answers(f.phone));
            rows.questions.append(true);
            let v = match (f.word_row, f.token) {
                (Some(_), Some(t)) => vectors.get(&s.sentence_id, t),
                _ => None,
            };
            if f.word_row.is_some() && v.is_none() {
                add("speech_frames_without_embedding", 1.0);
            }
            if f.word_row.is_none() {
                add("silence_frames", 1.0);
            }
            rows.embedding.values().append_slice(v.unwrap_or(&zeros));
            rows.embedding.append(true);
        }
    }
    Ok(ShardOutput::new(rows.finish()?, Vec::new(), stats))
}

/// The word_embeddings vectors by (sentence_id, word_index).
struct Embeddings {
    values: Vec<f32>,
    width: usize,
    row: HashMap<String, HashMap<i32, usize>>,
}

impl Embeddings {
    fn of(b: &RecordBatch) -> Result<Self, InputError> {
        let (values, width) = float_list(b, "vector", "word_embeddings.vector")?;
        let sid = b
            .column_by_name("sentence_id")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::StringArray>())
            .ok_or_else(|| InputError::at("word_embeddings.sentence_id", "missing column"))?;
        let wi = b
            .column_by_name("word_index")
            .and_then(|c| c.as_any().downcast_ref::<arrow_array::Int32Array>())
            .ok_or_else(|| InputError::at("word_embeddings.word_index", "missing column"))?;
        let mut row: HashMap<String, HashMap<i32, usize>> = HashMap::new();
        for r in 0..b.num_rows() {
            row.entry(sid.value(r).to_string())
                .or_default()
                .insert(wi.value(r), r);
        }
        Ok(Self {
            values,
            width: if b.num_rows() == 0 { WIDTH } else { width },
            row,
        })
    }

    fn get(&self, sentence: &str, word: i32) -> Option<&[f32]> {
        let r = *self.row.get(sentence)?.get(&word)?;
        Some(&self.values[r * self.width..(r + 1) * self.width])
    }
}

/// Human summary of the stage's stats, summed over shards.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    let frames = get("frames").max(1.0);
    let mut s = format!(
        "{} sentences, {} frames ({:.0}% silence), {} phrases",
        get("sentences"),
        get("frames"),
        100.0 * get("silence_frames") / frames,
        get("phrases")
    );
    if get("unaligned") > 0.0 {
        s.push_str(&format!(
            "; {} sentences without an alignment (see align)",
            get("unaligned")
        ));
    }
    if get("speech_frames_without_embedding") > 0.0 {
        s.push_str(&format!(
            "; {} speech frames without a word embedding (zeros)",
            get("speech_frames_without_embedding")
        ));
    }
    s
}
