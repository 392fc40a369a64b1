//! Stage `lexicon`: table `sentences` (every shard) -> table `lexicon`:
//! every normalised word of the corpus's sentences with its pronunciations
//! and their source ([`crate::lexicon`]), and the reader the aligner uses to
//! pronounce a sentence.

use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::sync::Arc;

use arrow::array::{
    Array, ArrayRef, Int32Array, Int32Builder, ListArray, ListBuilder, StringArray, StringBuilder,
};
use arrow::record_batch::RecordBatch;
use gesture_schemas::LEXICON;
use serde::{Deserialize, Serialize};

use crate::error::InputError;
use crate::lexicon::{Lexicon, normalise, phone_index};
use crate::output::ShardOutput;
use crate::tables::segment::sentence_words;

/// Code version of the lexicon stage; bump when its output changes.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LexiconParams {
    /// Pronunciation file of the user's, relative to the corpus folder
    /// (CMUdict format: `WORD PH1 PH2 ...`, `WORD(2)` for alternatives);
    /// its entries replace CMUdict's. "" for none.
    pub user_lexicon: String,
}

/// The lexicon of every word in `sentences` (all the corpus's shards).
pub fn lexicon_table(
    sentences: &[RecordBatch],
    lexicon: &Lexicon,
) -> Result<ShardOutput, InputError> {
    let mut tokens = Vec::new();
    for batch in sentences {
        for s in sentence_words(batch)? {
            tokens.extend(s.words);
        }
    }
    words_table(&tokens, lexicon)
}

/// The lexicon of the words of transcript `tokens` (as written).
pub fn words_table(tokens: &[String], lexicon: &Lexicon) -> Result<ShardOutput, InputError> {
    let mut words = BTreeSet::new();
    for token in tokens {
        words.extend(normalise(token, &|w| lexicon.contains(w)));
    }
    let mut word_col = StringBuilder::new();
    let mut variant = Int32Builder::new();
    let mut phones = ListBuilder::new(StringBuilder::new());
    let mut stress = ListBuilder::new(Int32Builder::new());
    let mut source = StringBuilder::new();
    let mut stats: BTreeMap<String, f64> = BTreeMap::new();
    for w in &words {
        let entry = lexicon.lookup(w);
        *stats
            .entry(format!("words_{}", entry.source.as_str()))
            .or_insert(0.0) += 1.0;
        *stats.entry("words".into()).or_insert(0.0) += 1.0;
        for (v, p) in entry.prons.iter().enumerate() {
            word_col.append_value(w);
            variant.append_value(v as i32);
            for ph in &p.phones {
                phones.values().append_value(ph);
            }
            phones.append(true);
            for &s in &p.stress {
                stress.values().append_value(i32::from(s));
            }
            stress.append(true);
            source.append_value(entry.source.as_str());
        }
    }
    let columns: Vec<ArrayRef> = vec![
        Arc::new(word_col.finish()),
        Arc::new(variant.finish()),
        Arc::new(phones.finish()),
        Arc::new(stress.finish()),
        Arc::new(source.finish()),
    ];
    let batch = RecordBatch::try_new(LEXICON.schema(), columns)
        .map_err(|e| InputError::new(format!("internal: lexicon table: {e}")))?;
    Ok(ShardOutput::new(batch, Vec::new(), stats))
}

/// Human summary of the lexicon stage's stats.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    format!(
        "{} words: {} from the user lexicon, {} from CMUdict, {} built-in, {} by letter-to-sound",
        get("words"),
        get("words_user"),
        get("words_cmudict"),
        get("words_builtin"),
        get("words_g2p")
    )
}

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
