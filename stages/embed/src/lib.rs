//! Word embeddings (paper 2.2.1): a 96-D vector per transcript word.
//!
//! Owns the providers behind one interface, [`Embedder`]:
//! - `spacy` (the paper's): spaCy `en_core_web_sm`'s `tok2vec` output
//!   (`doc.tensor`), computed natively: the tokenizer ([`tokenizer`]), the
//!   lexical attributes ([`lexeme`]), the hashes ([`hash`]) and the network
//!   ([`tok2vec`]), loaded from a model folder's files ([`spacy`]);
//! - `static`: a word2vec / GloVe / fastText text file reduced to 96-D by a
//!   PCA fitted on the training split's words ([`static_vectors`]);
//! - `none`: zeros, for ablations.
//!
//! A sentence is embedded as one text (its words joined by single spaces), so
//! spaCy's vectors see the sentence as context; a word's vector is the mean
//! of its tokens' vectors, tokens without a letter or digit left out unless
//! the word has nothing else ([`pool`]). Reads no files: the caller passes
//! the model files' bytes.

pub mod hash;
pub mod lexeme;
pub mod spacy;
pub mod static_vectors;
mod symbols;
pub mod tok2vec;
pub mod tokenizer;

pub use spacy::{SpacyDoc, SpacyFiles, SpacyModel};
pub use static_vectors::{StaticFit, StaticVectors};

/// Width of every provider's vectors (spaCy's tok2vec width; the paper's 96).
pub const WIDTH: usize = 96;

/// Format version of the embeddings: bumped when a provider's vectors change
/// for the same inputs.
pub const VERSION: u32 = 1;

#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum EmbedError {
    /// A model folder or vectors file this code cannot use.
    #[error("{0}")]
    Model(String),
}

/// One transcript word's vector and the tokens it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct WordVector {
    /// The provider's tokens of the word (spaCy's tokens; the looked-up key
    /// for `static`; none for `none`).
    pub tokens: Vec<String>,
    /// [`WIDTH`] values.
    pub vector: Vec<f32>,
    /// False when the provider had no vector for the word (zeros then).
    pub known: bool,
}

/// A provider, ready to embed.
pub enum Embedder {
    Spacy(Box<SpacyModel>),
    Static(StaticVectors),
    None,
}

impl Embedder {
    /// The provider's name as `[embeddings] provider` spells it.
    pub fn provider(&self) -> &'static str {
        match self {
            Embedder::Spacy(_) => "spacy",
            Embedder::Static(_) => "static",
            Embedder::None => "none",
        }
    }

    /// The vectors of one sentence's words, in order.
    pub fn embed_words(&self, words: &[&str]) -> Vec<WordVector> {
        self.embed_sentences(&[words]).pop().unwrap_or_default()
    }

    /// [`Self::embed_words`] of each sentence (spaCy runs them in batches).
    pub fn embed_sentences(&self, sentences: &[&[&str]]) -> Vec<Vec<WordVector>> {
        match self {
            Embedder::Spacy(model) => {
                let texts: Vec<String> = sentences.iter().map(|w| w.join(" ")).collect();
                let refs: Vec<&str> = texts.iter().map(String::as_str).collect();
                let docs = model.embed_batch(&refs);
                sentences
                    .iter()
                    .zip(&texts)
                    .zip(&docs)
                    .map(|((words, text), doc)| spacy_words(words, text, doc))
                    .collect()
            }
            _ => sentences.iter().map(|w| self.embed_one(w)).collect(),
        }
    }

    fn embed_one(&self, words: &[&str]) -> Vec<WordVector> {
        match self {
            Embedder::Spacy(_) => unreachable!("batched in embed_sentences"),
            Embedder::Static(vectors) => words.iter().map(|w| vectors.word(w)).collect(),
            Embedder::None => words
                .iter()
                .map(|_| WordVector {
                    tokens: Vec::new(),
                    vector: vec![0.0; WIDTH],
                    known: true,
                })
                .collect(),
        }
    }
}

/// Whether a token counts for its word's mean: it has a letter or a digit.
fn is_wordlike(token: &str) -> bool {
    token.chars().any(char::is_alphanumeric)
}

/// The mean of `rows` (each [`WIDTH`] long) of `tensor`.
fn mean_rows(tensor: &[f32], rows: &[usize]) -> Vec<f32> {
    let mut v = vec![0.0f32; WIDTH];
    for &r in rows {
        for (a, b) in v.iter_mut().zip(&tensor[r * WIDTH..(r + 1) * WIDTH]) {
            *a += b;
        }
    }
    let n = rows.len().max(1) as f32;
    v.iter_mut().for_each(|a| *a /= n);
    v
}

/// A word's vector from its tokens: the mean over its word-like tokens, or
/// over all of them when it has none (a word that is only punctuation).
pub fn pool(tensor: &[f32], tokens: &[(usize, &str)]) -> Vec<f32> {
    let wordlike: Vec<usize> = tokens
        .iter()
        .filter(|(_, t)| is_wordlike(t))
        .map(|&(i, _)| i)
        .collect();
    if wordlike.is_empty() {
        mean_rows(tensor, &tokens.iter().map(|&(i, _)| i).collect::<Vec<_>>())
    } else {
        mean_rows(tensor, &wordlike)
    }
}

fn spacy_words(words: &[&str], text: &str, doc: &SpacyDoc) -> Vec<WordVector> {
    // Word i covers bytes [starts[i], starts[i] + len); a token belongs to
    // the word its first byte falls in (tokens never cross a single space).
    let mut starts = Vec::with_capacity(words.len());
    let mut at = 0;
    for w in words {
        starts.push(at);
        at += w.len() + 1;
    }
    let mut by_word: Vec<Vec<(usize, &str)>> = vec![Vec::new(); words.len()];
    for (i, t) in doc.tokens.iter().enumerate() {
        let w = starts.partition_point(|&s| s <= t.start).saturating_sub(1);
        if t.start < starts[w] + words[w].len() {
            by_word[w].push((i, t.text(text)));
        }
    }
    by_word
        .into_iter()
        .map(|toks| WordVector {
            known: !toks.is_empty(),
            vector: if toks.is_empty() {
                vec![0.0; WIDTH]
            } else {
                pool(&doc.tensor, &toks)
            },
            tokens: toks.iter().map(|(_, t)| t.to_string()).collect(),
        })
        .collect()
}
