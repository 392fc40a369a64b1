//! Stage `lexicon`: table `sentences` (every shard) -> table `lexicon`:
//! every normalised word of the corpus's sentences with its pronunciations
//! and their source ([`gesture_lexicon`]), and the reader the aligner uses to
//! pronounce a sentence.

use std::collections::{BTreeMap, BTreeSet};
use std::sync::Arc;

use arrow_array::ArrayRef;
use arrow_array::RecordBatch;
use arrow_array::builder::{Int32Builder, ListBuilder, StringBuilder};
use gesture_schemas::LEXICON;
use serde::{Deserialize, Serialize};

use crate::tables::segment::sentence_words;
use gesture_core::error::InputError;
use gesture_core::output::ShardOutput;
use gesture_lexicon::{Lexicon, normalise};

pub use gesture_lexicon::pronouncer::{PhonePron, Pronouncer};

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
