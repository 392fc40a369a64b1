//! Stage `segment`: table `recordings` -> table `sentences` (paper 2.1.1).
//!
//! Rules, in order:
//! 1. Each transcript segment (a Google STT result) is split on its own; no
//!    sentence spans two segments (`split_at_segments = false` joins them).
//! 2. Inside a segment a word ends a sentence when, after any closing quotes
//!    or brackets, it ends with one of `sentence_end` (default `.?!`, plus
//!    `…`). A final `.` does not end a sentence when the word is in
//!    `abbreviations` (case-insensitive: Mr., Dr., e.g., ...) or is a single
//!    letter initial (`J.`). Decimals such as `3.5` do not end in `.`.
//! 3. A segment's words after its last sentence end form one more sentence
//!    (a segment without final punctuation is one sentence). Empty segments
//!    give none.
//! 4. A transcript with no sentence punctuation at all (an MFA TextGrid,
//!    word timestamps; no word ends a sentence by rule 2) is cut by its
//!    timing instead: a pause of at least `pause_s` between timed words ends
//!    a sentence, and a sentence longer than `max_sentence_s` is cut at its
//!    longest pause (to the millisecond; among equals the one nearest its
//!    middle word) until none is. Untimed words give no pauses (an untimed
//!    unpunctuated transcript stays one sentence per segment). Punctuated
//!    transcripts keep rules 1-3 only, as the paper does.
//! 5. A sentence holding a word whose times ingest flagged (negative,
//!    reversed, overlapping or out of order, past the audio) is dropped and
//!    reported with that word's file and field; its index is not reused, so
//!    the other sentences keep their ids.
//! 6. Times: first timed word's start to last timed word's end. Untimed
//!    sentences have null times, except that an untimed transcript making a
//!    single sentence spans the whole audio. Frames follow the shared grid
//!    (`gesture_schemas::FrameGrid`).

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::builder::{Float64Builder, ListBuilder, StringBuilder, StructBuilder};
use arrow_array::{
    Array, ArrayRef, Float64Array, Int32Array, Int64Array, ListArray, StringArray, StructArray,
};
use arrow_schema::DataType;
use gesture_schemas::{FrameGrid, SENTENCES};
use serde::{Deserialize, Serialize};

use gesture_core::columns::column;
use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;

pub use gesture_lexicon::sentences::{SentenceWords, sentence_words};

mod pauses;
pub use pauses::{DEFAULT_MAX_SENTENCE_S, DEFAULT_PAUSE_S};
use pauses::{is_default_max_sentence, is_default_pause};

/// Version of the segment code; bump when its output changes for the same input.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SegmentParams {
    /// Frame rate of the shared frame grid, Hz (the paper's 20 fps).
    pub fps: f64,
    /// Characters that end a sentence when they end a word.
    pub sentence_end: String,
    /// Words ending in '.' that do not end a sentence.
    pub abbreviations: Vec<String>,
    /// Whether transcript segments are sentence boundaries.
    pub split_at_segments: bool,
    /// In a transcript without sentence punctuation, the pause between
    /// timed words that ends a sentence, s (rule 4). Left out of the
    /// stage's fingerprint at its default, as is `max_sentence_s`, so builds
    /// made before the rule existed keep their keys.
    #[serde(skip_serializing_if = "is_default_pause")]
    pub pause_s: f64,
    /// In a transcript without sentence punctuation, the longest sentence,
    /// s: a longer one is cut at its longest pause (rule 4).
    #[serde(skip_serializing_if = "is_default_max_sentence")]
    pub max_sentence_s: f64,
}

impl Default for SegmentParams {
    fn default() -> Self {
        Self {
            fps: 20.0,
            sentence_end: ".?!".into(),
            abbreviations: [
                "mr.", "mrs.", "ms.", "dr.", "prof.", "st.", "jr.", "sr.", "vs.", "e.g.", "i.e.",
                "cf.", "mt.", "approx.",
            ]
            .map(String::from)
            .to_vec(),
            split_at_segments: true,
            pause_s: DEFAULT_PAUSE_S,
            max_sentence_s: DEFAULT_MAX_SENTENCE_S,
        }
    }
}

impl SegmentParams {
    /// Whether `word` ends a sentence (rule 2).
    pub fn ends_sentence(&self, word: &str) -> bool {
        let w = word.trim_end_matches(['"', '\'', ')', ']', '}', '”', '’', '»']);
        let Some(last) = w.chars().last() else {
            return false;
        };
        if last == '…' {
            return true;
        }
        if !self.sentence_end.contains(last) {
            return false;
        }
        if last == '.' {
            let is_abbreviation = self.abbreviations.iter().any(|a| a.eq_ignore_ascii_case(w));
            let mut chars = w.chars();
            let is_initial = matches!((chars.next(), chars.next(), chars.next()), (Some(c), Some('.'), None) if c.is_alphabetic());
            let is_ellipsis = w.ends_with("..");
            if (is_abbreviation || is_initial) && !is_ellipsis {
                return false;
            }
        }
        true
    }
}

struct WordRef {
    segment: i32,
    word: String,
    start_s: Option<f64>,
    end_s: Option<f64>,
    time_error: Option<String>,
}

struct Sentence {
    index: i32,
    segment: i32,
    words: Vec<usize>,
}

/// Cut every recording of `recordings` into sentences.
pub fn segment(
    recordings: &RecordBatch,
    params: &SegmentParams,
) -> Result<ShardOutput, InputError> {
    if !(params.fps.is_finite() && params.fps > 0.0) {
        return Err(InputError::at(
            "segment.fps",
            format!("must be a positive frame rate, got {}", params.fps),
        ));
    }
    for (key, v) in [
        ("segment.pause_s", params.pause_s),
        ("segment.max_sentence_s", params.max_sentence_s),
    ] {
        if !(v.is_finite() && v > 0.0) {
            return Err(InputError::at(
                key,
                format!("must be a positive time in seconds, got {v}"),
            ));
        }
    }
    let grid = FrameGrid::new(params.fps);
    let ids = column::<StringArray>(recordings, "recordings", "recording_id")?;
    let splits = column::<StringArray>(recordings, "recordings", "split")?;
    let files = column::<StringArray>(recordings, "recordings", "transcript_file")?;
    let durations = column::<Float64Array>(recordings, "recordings", "audio_duration_s")?;
    let words = column::<ListArray>(recordings, "recordings", "words")?;

    let mut out = Builder::new();
    let mut issues = Vec::new();
    let mut stats = BTreeMap::new();
    for row in 0..recordings.num_rows() {
        if words.is_null(row) {
            continue;
        }
        let rec = ids.value(row);
        let file = (!files.is_null(row)).then(|| files.value(row));
        let ws = read_words(&words.value(row))?;
        let sentences = split(&ws, params);
        let whole_untimed = sentences.len() == 1 && ws.iter().all(|w| w.start_s.is_none());
        for s in &sentences {
            let id = format!("{rec}_s{:04}", s.index);
            if let Some(err) = s.words.iter().find_map(|&i| ws[i].time_error.as_ref()) {
                let mut e = InputError::new(format!("{err}; sentence dropped"));
                e.file = file.map(str::to_string);
                issues.push(Issue::dropped(id, e));
                *stats.entry("dropped".into()).or_insert(0.0) += 1.0;
                continue;
            }
            let timed: Vec<&WordRef> = s
                .words
                .iter()
                .map(|&i| &ws[i])
                .filter(|w| w.start_s.is_some())
                .collect();
            let span = match (timed.first(), timed.last()) {
                (Some(a), Some(b)) => Some((a.start_s.unwrap_or(0.0), b.end_s.unwrap_or(0.0))),
                _ if whole_untimed => Some((0.0, durations.value(row))),
                _ => None,
            };
            out.push(rec, &id, s, splits.value(row), span, &grid, &ws);
            *stats.entry("sentences".into()).or_insert(0.0) += 1.0;
            if let Some((a, b)) = span {
                *stats.entry("timed_sentences".into()).or_insert(0.0) += 1.0;
                *stats.entry("timed_duration_s".into()).or_insert(0.0) += b - a;
            }
        }
    }
    let batch = out.finish(params.fps)?;
    Ok(ShardOutput::new(batch, issues, stats))
}

/// Each recording of `recordings` as one sentence without words over its
/// whole audio (`<recording>_s0000`): what `gesture synthesize` predicts
/// from when it has the audio alone.
pub fn unworded(
    recordings: &RecordBatch,
    params: &SegmentParams,
) -> Result<ShardOutput, InputError> {
    let grid = FrameGrid::new(params.fps);
    let ids = column::<StringArray>(recordings, "recordings", "recording_id")?;
    let splits = column::<StringArray>(recordings, "recordings", "split")?;
    let durations = column::<Float64Array>(recordings, "recordings", "audio_duration_s")?;
    let mut out = Builder::new();
    let whole = Sentence {
        index: 0,
        segment: 0,
        words: Vec::new(),
    };
    for row in 0..recordings.num_rows() {
        let rec = ids.value(row);
        let span = Some((0.0, durations.value(row)));
        out.push(
            rec,
            &format!("{rec}_s0000"),
            &whole,
            splits.value(row),
            span,
            &grid,
            &[],
        );
    }
    let mut stats = BTreeMap::new();
    stats.insert("sentences".into(), recordings.num_rows() as f64);
    Ok(ShardOutput::new(out.finish(params.fps)?, Vec::new(), stats))
}

/// One sentence's place on the frame grid, as later stages read it.
#[derive(Debug, Clone, PartialEq)]
pub struct SentenceFrames {
    pub recording_id: String,
    pub sentence_id: String,
    pub fps: f64,
    /// (first recording frame, frame count); None for untimed sentences.
    pub frames: Option<(i64, i32)>,
}

/// The frame ranges of every sentence of a `sentences` batch.
pub fn sentence_frames(sentences: &RecordBatch) -> Result<Vec<SentenceFrames>, InputError> {
    let ids = column::<StringArray>(sentences, "sentences", "sentence_id")?;
    let recs = column::<StringArray>(sentences, "sentences", "recording_id")?;
    let fps = column::<Float64Array>(sentences, "sentences", "fps")?;
    let starts = column::<Int64Array>(sentences, "sentences", "frame_start")?;
    let counts = column::<Int32Array>(sentences, "sentences", "frame_count")?;
    Ok((0..sentences.num_rows())
        .map(|r| SentenceFrames {
            recording_id: recs.value(r).to_string(),
            sentence_id: ids.value(r).to_string(),
            fps: fps.value(r),
            frames: (!starts.is_null(r) && !counts.is_null(r))
                .then(|| (starts.value(r), counts.value(r))),
        })
        .collect())
}

/// Human summary of the stage's stats, summed over shards.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    let timed = get("timed_sentences");
    let mean = if timed > 0.0 {
        get("timed_duration_s") / timed
    } else {
        0.0
    };
    format!(
        "{} sentences, mean duration {:.2} s over {} timed ({} dropped for bad word times)",
        get("sentences"),
        mean,
        timed,
        get("dropped")
    )
}

fn split(ws: &[WordRef], params: &SegmentParams) -> Vec<Sentence> {
    let mut sentences = Vec::new();
    let mut current: Vec<usize> = Vec::new();
    let flush = |current: &mut Vec<usize>, sentences: &mut Vec<Sentence>| {
        if let Some(&first) = current.first() {
            sentences.push(Sentence {
                index: sentences.len() as i32,
                segment: ws[first].segment,
                words: std::mem::take(current),
            });
        }
    };
    let mut punctuated = false;
    for (i, w) in ws.iter().enumerate() {
        if params.split_at_segments && i > 0 && ws[i - 1].segment != w.segment {
            flush(&mut current, &mut sentences);
        }
        current.push(i);
        if params.ends_sentence(&w.word) {
            punctuated = true;
            flush(&mut current, &mut sentences);
        }
    }
    flush(&mut current, &mut sentences);
    if punctuated {
        return sentences;
    }
    // Rule 4: no sentence punctuation anywhere; cut by the pauses.
    let mut pieces = Vec::new();
    for s in sentences {
        for run in pauses::split_at_pauses(ws, s.words, params.pause_s) {
            pauses::cap_length(ws, run, params.max_sentence_s, &mut pieces);
        }
    }
    pieces
        .into_iter()
        .enumerate()
        .map(|(i, words)| Sentence {
            index: i as i32,
            segment: ws[words[0]].segment,
            words,
        })
        .collect()
}

fn read_words(list: &ArrayRef) -> Result<Vec<WordRef>, InputError> {
    let st = list
        .as_any()
        .downcast_ref::<StructArray>()
        .ok_or_else(|| InputError::at("recordings.words", "expected a list of structs"))?;
    let field = |name: &str| {
        st.column_by_name(name)
            .ok_or_else(|| InputError::at(format!("recordings.words.{name}"), "missing field"))
    };
    let seg = field("segment")?
        .as_any()
        .downcast_ref::<Int32Array>()
        .cloned();
    let word = field("word")?
        .as_any()
        .downcast_ref::<StringArray>()
        .cloned();
    let start = field("start_s")?
        .as_any()
        .downcast_ref::<Float64Array>()
        .cloned();
    let end = field("end_s")?
        .as_any()
        .downcast_ref::<Float64Array>()
        .cloned();
    let err = field("time_error")?
        .as_any()
        .downcast_ref::<StringArray>()
        .cloned();
    let (Some(seg), Some(word), Some(start), Some(end), Some(err)) = (seg, word, start, end, err)
    else {
        return Err(InputError::at("recordings.words", "unexpected field types"));
    };
    let opt_f = |a: &Float64Array, i: usize| (!a.is_null(i)).then(|| a.value(i));
    Ok((0..st.len())
        .map(|i| WordRef {
            segment: seg.value(i),
            word: word.value(i).to_string(),
            start_s: opt_f(&start, i),
            end_s: opt_f(&end, i),
            time_error: (!err.is_null(i)).then(|| err.value(i).to_string()),
        })
        .collect())
}

/// Column builders of the sentences table.
struct Builder {
    recording: Vec<String>,
    id: Vec<String>,
    index: Vec<i32>,
    split: Vec<String>,
    segment: Vec<i32>,
    start: Vec<Option<f64>>,
    end: Vec<Option<f64>>,
    frame_start: Vec<Option<i64>>,
    frame_count: Vec<Option<i32>>,
    text: Vec<String>,
    words: ListBuilder<StructBuilder>,
}

impl Builder {
    fn new() -> Self {
        let DataType::List(item) = SENTENCES
            .schema()
            .field_with_name("words")
            .expect("schema")
            .data_type()
            .clone()
        else {
            unreachable!("words is a list")
        };
        let DataType::Struct(fields) = item.data_type().clone() else {
            unreachable!("of structs")
        };
        Self {
            recording: Vec::new(),
            id: Vec::new(),
            index: Vec::new(),
            split: Vec::new(),
            segment: Vec::new(),
            start: Vec::new(),
            end: Vec::new(),
            frame_start: Vec::new(),
            frame_count: Vec::new(),
            text: Vec::new(),
            words: ListBuilder::new(StructBuilder::from_fields(fields, 0)).with_field(item),
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn push(
        &mut self,
        rec: &str,
        id: &str,
        s: &Sentence,
        split: &str,
        span: Option<(f64, f64)>,
        grid: &FrameGrid,
        ws: &[WordRef],
    ) {
        self.recording.push(rec.to_string());
        self.id.push(id.to_string());
        self.index.push(s.index);
        self.split.push(split.to_string());
        self.segment.push(s.segment);
        self.start.push(span.map(|x| x.0));
        self.end.push(span.map(|x| x.1));
        let frames = span.map(|(a, b)| grid.frames_in(a, b));
        self.frame_start.push(frames.map(|f| f.0));
        self.frame_count.push(frames.map(|f| (f.1 - f.0) as i32));
        let text: Vec<&str> = s.words.iter().map(|&i| ws[i].word.as_str()).collect();
        self.text.push(text.join(" "));
        for &i in &s.words {
            let sb = self.words.values();
            sb.field_builder::<StringBuilder>(0)
                .expect("word")
                .append_value(&ws[i].word);
            sb.field_builder::<Float64Builder>(1)
                .expect("start")
                .append_option(ws[i].start_s);
            sb.field_builder::<Float64Builder>(2)
                .expect("end")
                .append_option(ws[i].end_s);
            sb.append(true);
        }
        self.words.append(true);
    }

    fn finish(mut self, fps: f64) -> Result<RecordBatch, InputError> {
        let n = self.id.len();
        let words = self.words.finish();
        let word_count: Vec<i32> = (0..n).map(|i| words.value_length(i)).collect();
        let duration: Vec<Option<f64>> = self
            .start
            .iter()
            .zip(&self.end)
            .map(|(a, b)| Some((*b)? - (*a)?))
            .collect();
        let columns: Vec<ArrayRef> = vec![
            Arc::new(StringArray::from(self.recording)),
            Arc::new(StringArray::from(self.id)),
            Arc::new(Int32Array::from(self.index)),
            Arc::new(StringArray::from(self.split)),
            Arc::new(Int32Array::from(self.segment)),
            Arc::new(Float64Array::from(self.start)),
            Arc::new(Float64Array::from(self.end)),
            Arc::new(Float64Array::from(duration)),
            Arc::new(Float64Array::from(vec![fps; n])),
            Arc::new(Int64Array::from(self.frame_start)),
            Arc::new(Int32Array::from(self.frame_count)),
            Arc::new(StringArray::from(self.text)),
            Arc::new(Int32Array::from(word_count)),
            Arc::new(words),
        ];
        RecordBatch::try_new(SENTENCES.schema(), columns)
            .map_err(|e| InputError::new(format!("internal: sentences batch: {e}")))
    }
}

#[cfg(test)]
mod tests;
