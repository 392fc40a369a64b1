//! Stage `word_embeddings`: table `sentences` (one recording) + a provider
//! ([`gesture_embed::Embedder`]) -> table `word_embeddings`, one row per
//! transcript word with its tokens and 96-D vector.

use std::collections::BTreeMap;
use std::sync::Arc;

use arrow_array::RecordBatch;
use arrow_array::builder::{
    BooleanBuilder, Float32Builder, Int32Builder, ListBuilder, StringBuilder,
};
use arrow_array::{ArrayRef, StringArray};
use gesture_schemas::{EMBEDDING_STATS, WORD_EMBEDDINGS};
use serde::{Deserialize, Serialize};

use crate::tables::segment::sentence_words;
use gesture_core::columns::{MeanStd, float_list, stats_batch};
use gesture_core::error::InputError;
use gesture_core::output::ShardOutput;
use gesture_embed::Embedder;

/// Code version of the stage; bump when its output changes.
pub const VERSION: u32 = gesture_embed::VERSION;

/// Parquet metadata key naming the provider that made a shard.
pub const PROVIDER_KEY: &str = "gesture.embedding_provider";

/// Which provider gives the vectors (`[embeddings] provider`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Provider {
    /// spaCy en_core_web_sm's tok2vec, computed natively (the paper's).
    #[default]
    Spacy,
    /// A pretrained vectors file reduced to 96-D by PCA on the train split.
    Static,
    /// Zeros: the ablation without word embeddings.
    None,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct EmbeddingsParams {
    pub provider: Provider,
    /// spaCy model folder (config.cfg, tok2vec/, tokenizer, vocab/); "" for
    /// the one `make models` unpacks.
    pub spacy_model: String,
    /// Vectors file for `static` (word2vec text, GloVe, fastText .vec),
    /// relative to the working folder or absolute.
    pub static_vectors: String,
}

/// The embeddings of every word of every sentence in `sentences`.
pub fn word_embeddings(
    sentences: &RecordBatch,
    embedder: &Embedder,
) -> Result<ShardOutput, InputError> {
    let recordings = sentences
        .column_by_name("recording_id")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>())
        .ok_or_else(|| InputError::at("sentences.recording_id", "missing column or wrong type"))?;
    let mut rec = StringBuilder::new();
    let mut sid = StringBuilder::new();
    let mut index = Int32Builder::new();
    let mut word = StringBuilder::new();
    let mut tokens = ListBuilder::new(StringBuilder::new());
    let mut known = BooleanBuilder::new();
    let mut vector = ListBuilder::new(Float32Builder::new());
    let (mut words, mut unknown, mut token_count) = (0.0, 0.0, 0.0);
    let all = sentence_words(sentences)?;
    let words_of: Vec<Vec<&str>> = all
        .iter()
        .map(|s| s.words.iter().map(String::as_str).collect())
        .collect();
    let refs: Vec<&[&str]> = words_of.iter().map(Vec::as_slice).collect();
    let vectors = embedder.embed_sentences(&refs);
    for (row, (s, vs)) in all.iter().zip(vectors).enumerate() {
        for (i, (w, v)) in s.words.iter().zip(vs).enumerate() {
            rec.append_value(recordings.value(row));
            sid.append_value(&s.sentence_id);
            index.append_value(i as i32);
            word.append_value(w);
            for t in &v.tokens {
                tokens.values().append_value(t);
            }
            tokens.append(true);
            known.append_value(v.known);
            vector.values().append_slice(&v.vector);
            vector.append(true);
            words += 1.0;
            token_count += v.tokens.len() as f64;
            if !v.known {
                unknown += 1.0;
            }
        }
    }
    let columns: Vec<ArrayRef> = vec![
        Arc::new(rec.finish()),
        Arc::new(sid.finish()),
        Arc::new(index.finish()),
        Arc::new(word.finish()),
        Arc::new(tokens.finish()),
        Arc::new(known.finish()),
        Arc::new(vector.finish()),
    ];
    let batch = RecordBatch::try_new(WORD_EMBEDDINGS.schema(), columns)
        .map_err(|e| InputError::new(format!("internal: word_embeddings table: {e}")))?;
    let stats = BTreeMap::from([
        ("words".to_string(), words),
        ("unknown_words".to_string(), unknown),
        ("tokens".to_string(), token_count),
    ]);
    let mut out = ShardOutput::new(batch, Vec::new(), stats);
    out.metadata
        .insert(PROVIDER_KEY.into(), embedder.provider().to_string());
    Ok(out)
}

/// Per-dimension mean and population std of the vectors of `tables` (the
/// train split's word_embeddings shards), each transcript word once.
pub fn embedding_stats(tables: &[RecordBatch]) -> Result<ShardOutput, InputError> {
    let mut acc = MeanStd::new(gesture_embed::WIDTH);
    for t in tables {
        let (values, width) = float_list(t, "vector", "word_embeddings.vector")?;
        if values.is_empty() {
            continue;
        }
        if width != acc.dims() {
            return Err(InputError::at(
                "word_embeddings.vector",
                format!("{width} values per word, expected {}", acc.dims()),
            ));
        }
        for row in values.chunks_exact(width) {
            acc.add(row.iter().map(|&v| f64::from(v)));
        }
    }
    let batch = stats_batch(EMBEDDING_STATS.schema(), &acc, |d| {
        ("embedding".to_string(), d as i32)
    })?;
    let stats = BTreeMap::from([("words".to_string(), acc.finish().2 as f64)]);
    Ok(ShardOutput::new(batch, Vec::new(), stats))
}

/// Human summary of the stage's stats, summed over shards.
pub fn summary(stats: &BTreeMap<String, f64>) -> String {
    let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
    format!(
        "{} words embedded ({} tokens); {} without a vector (zeros)",
        get("words"),
        get("tokens"),
        get("unknown_words")
    )
}
