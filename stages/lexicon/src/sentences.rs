//! The words of a `sentences` table, as the lexicon and the aligner read them.

use arrow_array::RecordBatch;
use arrow_array::{Array, Float64Array, ListArray, StringArray, StructArray};
use gesture_core::columns::column;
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
    let ids = column::<StringArray>(sentences, "sentences", "sentence_id")?;
    let starts = column::<Float64Array>(sentences, "sentences", "start_s")?;
    let ends = column::<Float64Array>(sentences, "sentences", "end_s")?;
    let words = column::<ListArray>(sentences, "sentences", "words")?;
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
