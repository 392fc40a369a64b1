//! Alignments as later stages read them: word and phone intervals per
//! sentence, and the `alignments` table's rows (written by the aligner,
//! `gesture-align`; read by the text features and the evaluation).

use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::{Array, ArrayRef, Float64Array, Int32Array, StringArray};
use gesture_core::error::InputError;
use gesture_schemas::ALIGNMENTS;

/// One aligned interval.
#[derive(Debug, Clone, PartialEq)]
pub struct Aligned {
    pub label: String,
    pub start_s: f64,
    pub end_s: f64,
    /// Phones: the word (index in the sentence's word tier) they belong to.
    pub word_index: Option<i32>,
    /// Words: the transcript word (index in sentences.words) it came from.
    pub token: Option<i32>,
    pub stress: Option<i32>,
}

/// A sentence's word and phone tiers (silences included as `sil` / `sp`).
#[derive(Debug, Clone, PartialEq)]
pub struct SentenceAlignment {
    pub sentence_id: String,
    pub words: Vec<Aligned>,
    pub phones: Vec<Aligned>,
    /// Free phone loop minus forced alignment log-likelihood, per frame
    /// (>= 0; large when the transcript does not fit the audio).
    pub transcript_cost: f64,
    /// Seconds of untranscribed speech (the filler) between its words.
    pub untranscribed_s: f64,
    /// Seconds aligned to a silence (`sil`, `sp`) where the free phone loop
    /// hears a speech phone: speech the transcript leaves out.
    pub speech_in_silence_s: f64,
    /// Seconds the free phone loop hears speech phones in (the share's base).
    pub heard_speech_s: f64,
    /// The transcript cost of the same words in a shuffled order (seeded by
    /// the sentence id), when the sentence has enough words to shuffle.
    pub shuffled_cost: Option<f64>,
}

impl SentenceAlignment {
    /// Share of the speech the free phone loop hears that the transcript's
    /// words do not cover (the filler and speech inside silences).
    pub fn untranscribed_share(&self) -> f64 {
        if self.heard_speech_s <= 0.0 {
            return 0.0;
        }
        ((self.untranscribed_s + self.speech_in_silence_s) / self.heard_speech_s).min(1.0)
    }

    /// The transcript cost over the shuffled words' cost: near 1 when the
    /// order of the words does not matter to the audio (wrong words), well
    /// under 1 when it does.
    pub fn order_ratio(&self) -> Option<f64> {
        self.shuffled_cost
            .filter(|c| *c > 0.0)
            .map(|c| self.transcript_cost / c)
    }

    /// The longest phone that is not a silence.
    pub fn longest_phone(&self) -> Option<&Aligned> {
        self.phones
            .iter()
            .filter(|p| !is_silence_label(&p.label))
            .max_by(|x, y| (x.end_s - x.start_s).total_cmp(&(y.end_s - y.start_s)))
    }

    /// [`Self::longest_phone`]'s duration, s (0 without phones).
    pub fn longest_phone_s(&self) -> f64 {
        self.longest_phone().map_or(0.0, |p| p.end_s - p.start_s)
    }
}

/// The `alignments` rows of `sentences`.
pub fn table(
    recording_id: &str,
    sentences: &[SentenceAlignment],
) -> Result<RecordBatch, InputError> {
    let mut rec = Vec::new();
    let mut sid = Vec::new();
    let mut tier = Vec::new();
    let mut index = Vec::new();
    let mut label = Vec::new();
    let mut start = Vec::new();
    let mut end = Vec::new();
    let mut word_index = Vec::new();
    let mut token = Vec::new();
    let mut stress = Vec::new();
    for s in sentences {
        for (name, rows) in [("word", &s.words), ("phone", &s.phones)] {
            for (i, a) in rows.iter().enumerate() {
                rec.push(recording_id.to_string());
                sid.push(s.sentence_id.clone());
                tier.push(name);
                index.push(i as i32);
                label.push(a.label.clone());
                start.push(a.start_s);
                end.push(a.end_s);
                word_index.push(a.word_index);
                token.push(a.token);
                stress.push(a.stress);
            }
        }
    }
    let columns: Vec<ArrayRef> = vec![
        Arc::new(StringArray::from(rec)),
        Arc::new(StringArray::from(sid)),
        Arc::new(StringArray::from(tier)),
        Arc::new(Int32Array::from(index)),
        Arc::new(StringArray::from(label)),
        Arc::new(Float64Array::from(start)),
        Arc::new(Float64Array::from(end)),
        Arc::new(Int32Array::from(word_index)),
        Arc::new(Int32Array::from(token)),
        Arc::new(Int32Array::from(stress)),
    ];
    RecordBatch::try_new(ALIGNMENTS.schema(), columns)
        .map_err(|e| InputError::new(format!("internal: alignments table: {e}")))
}

/// The sentences of an `alignments` batch, in the order they first appear
/// (the inverse of [`table`]; the cost is not stored and reads as 0).
pub fn from_table(batch: &RecordBatch) -> Result<Vec<SentenceAlignment>, InputError> {
    fn get<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> Result<&'a T, InputError> {
        b.column_by_name(name)
            .and_then(|c| c.as_any().downcast_ref::<T>())
            .ok_or_else(|| {
                InputError::at(format!("alignments.{name}"), "missing column or wrong type")
            })
    }
    let sid = get::<StringArray>(batch, "sentence_id")?;
    let tier = get::<StringArray>(batch, "tier")?;
    let label = get::<StringArray>(batch, "label")?;
    let start = get::<Float64Array>(batch, "start_s")?;
    let end = get::<Float64Array>(batch, "end_s")?;
    let word_index = get::<Int32Array>(batch, "word_index")?;
    let token = get::<Int32Array>(batch, "token")?;
    let stress = get::<Int32Array>(batch, "stress")?;
    let opt = |a: &Int32Array, r: usize| (!a.is_null(r)).then(|| a.value(r));
    let mut out: Vec<SentenceAlignment> = Vec::new();
    for r in 0..batch.num_rows() {
        if out.last().is_none_or(|s| s.sentence_id != sid.value(r)) {
            out.push(SentenceAlignment {
                sentence_id: sid.value(r).to_string(),
                words: Vec::new(),
                phones: Vec::new(),
                transcript_cost: 0.0,
                untranscribed_s: 0.0,
                speech_in_silence_s: 0.0,
                heard_speech_s: 0.0,
                shuffled_cost: None,
            });
        }
        let s = out.last_mut().expect("pushed above");
        let row = Aligned {
            label: label.value(r).to_string(),
            start_s: start.value(r),
            end_s: end.value(r),
            word_index: opt(word_index, r),
            token: opt(token, r),
            stress: opt(stress, r),
        };
        match tier.value(r) {
            "word" => s.words.push(row),
            "phone" => s.phones.push(row),
            other => {
                return Err(InputError::at(
                    format!("alignments row {r}"),
                    format!("tier {other:?} is neither word nor phone"),
                ));
            }
        }
    }
    Ok(out)
}

/// Word-tier label of untranscribed speech (the filler between words).
pub const FILLER_LABEL: &str = "spn";

/// Whether an `alignments` label is a row without a transcript word:
/// silence (`sil`, `sp`) or untranscribed speech (`spn`, word tier only).
pub fn is_silence_label(label: &str) -> bool {
    label == "sil" || label == "sp" || label == FILLER_LABEL
}
