//! Pronunciations (phone indices and stress) by normalised word, as the
//! aligner reads them from a `lexicon` table.

use std::collections::HashMap;

use arrow_array::RecordBatch;
use arrow_array::{Array, Int32Array, ListArray, StringArray};
use gesture_core::error::InputError;

use crate::normalize::normalise;
use crate::phones::phone_index;

/// One pronunciation: phone indices into [`crate::lexicon::PHONES`], and stress per phone.
pub type PhonePron = (Vec<usize>, Vec<i8>);

/// Pronunciations (phone indices and stress) by normalised word, read from
/// a `lexicon` table.
#[derive(Debug, Clone, Default)]
pub struct Pronouncer {
    prons: HashMap<String, Vec<PhonePron>>,
}

impl Pronouncer {
    pub fn from_table(batch: &RecordBatch) -> Result<Self, InputError> {
        let col = |name: &str| {
            batch
                .column_by_name(name)
                .ok_or_else(|| InputError::at(format!("lexicon.{name}"), "missing column"))
        };
        let words = col("word")?.as_any().downcast_ref::<StringArray>().cloned();
        let phones = col("phones")?.as_any().downcast_ref::<ListArray>().cloned();
        let stress = col("stress")?.as_any().downcast_ref::<ListArray>().cloned();
        let (Some(words), Some(phones), Some(stress)) = (words, phones, stress) else {
            return Err(InputError::at("lexicon", "unexpected column types"));
        };
        let mut prons: HashMap<String, Vec<PhonePron>> = HashMap::new();
        for r in 0..batch.num_rows() {
            let ph = phones.value(r);
            let ph = ph
                .as_any()
                .downcast_ref::<StringArray>()
                .ok_or_else(|| InputError::at("lexicon.phones", "expected strings"))?;
            let st = stress.value(r);
            let st = st
                .as_any()
                .downcast_ref::<Int32Array>()
                .ok_or_else(|| InputError::at("lexicon.stress", "expected integers"))?;
            let idx = (0..ph.len())
                .map(|i| {
                    phone_index(ph.value(i)).ok_or_else(|| {
                        InputError::at(
                            format!("lexicon row {r}"),
                            format!("unknown phone {:?}", ph.value(i)),
                        )
                    })
                })
                .collect::<Result<Vec<_>, _>>()?;
            if idx.is_empty() || st.len() != idx.len() {
                return Err(InputError::at(
                    format!("lexicon row {r}"),
                    "empty pronunciation or stress of another length",
                ));
            }
            let stress = (0..st.len()).map(|i| st.value(i) as i8).collect();
            prons
                .entry(words.value(r).to_string())
                .or_default()
                .push((idx, stress));
        }
        Ok(Self { prons })
    }

    /// Pronunciations of a normalised word (empty when unknown).
    pub fn prons(&self, word: &str) -> &[PhonePron] {
        self.prons.get(word).map_or(&[], Vec::as_slice)
    }

    /// The normalised, pronounceable words of a sentence's transcript words,
    /// each with the index of the transcript word it came from.
    pub fn sentence_words(&self, tokens: &[String]) -> Vec<(String, usize)> {
        tokens
            .iter()
            .enumerate()
            .flat_map(|(i, t)| {
                normalise(t, &|w| self.prons.contains_key(w))
                    .into_iter()
                    .filter(|w| self.prons.contains_key(w))
                    .map(move |w| (w, i))
            })
            .collect()
    }
}
