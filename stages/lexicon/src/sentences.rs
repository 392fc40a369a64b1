//! The words of a `sentences` table, as the lexicon and the aligner read them.

use arrow_array::RecordBatch;
use arrow_array::{Array, Float64Array, ListArray, StringArray, StructArray};
use gesture_core::error::InputError;

/// One sentence's transcript span and words, as later stages read them.
#[derive(Debug, Clone, PartialEq)]
pub struct SentenceWords {
    pub sentence_id: String,
    /// (start_s, end_s); None for untimed sentences.
    pub span: Option<(f64, f64)>,
    /// Words as written, punctuation kept.
    pub words: Vec<String>,
}

/// The spans and words of every sentence of a `sentences` batch.
pub fn sentence_words(sentences: &RecordBatch) -> Result<Vec<SentenceWords>, InputError> {
    let ids = string_col(sentences, "sentence_id").map_err(sentences_err)?;
    let starts = column::<Float64Array>(sentences, "start_s").map_err(sentences_err)?;
    let ends = column::<Float64Array>(sentences, "end_s").map_err(sentences_err)?;
    let words = column::<ListArray>(sentences, "words").map_err(sentences_err)?;
    (0..sentences.num_rows())
        .map(|r| {
            let list = words.value(r);
            let st = list
                .as_any()
                .downcast_ref::<StructArray>()
                .and_then(|s| s.column_by_name("word"))
                .and_then(|c| c.as_any().downcast_ref::<StringArray>())
                .ok_or_else(|| InputError::at("sentences.words.word", "missing field"))?;
            Ok(SentenceWords {
                sentence_id: ids.value(r).to_string(),
                span: (!starts.is_null(r) && !ends.is_null(r))
                    .then(|| (starts.value(r), ends.value(r))),
                words: (0..st.len()).map(|i| st.value(i).to_string()).collect(),
            })
        })
        .collect()
}

/// `e` with its location moved from the recordings table to the sentences table
/// (the column readers name `recordings.<column>`).
pub fn sentences_err(e: InputError) -> InputError {
    InputError {
        location: e
            .location
            .map(|l| l.replacen("recordings.", "sentences.", 1)),
        ..e
    }
}

fn column<'a, T: 'static>(b: &'a RecordBatch, name: &str) -> Result<&'a T, InputError> {
    b.column_by_name(name)
        .and_then(|c| c.as_any().downcast_ref::<T>())
        .ok_or_else(|| InputError::at(format!("recordings.{name}"), "missing column or wrong type"))
}

fn string_col<'a>(b: &'a RecordBatch, name: &str) -> Result<&'a StringArray, InputError> {
    column::<StringArray>(b, name)
}
