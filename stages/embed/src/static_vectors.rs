//! The `static` provider: pretrained word vectors from a text file (word2vec
//! text format, GloVe, fastText `.vec`), reduced to [`WIDTH`] dimensions by a
//! PCA fitted on the training split's words. The fit keeps the reduced
//! vectors of the corpus's words only, so embedding needs no second read of
//! a file that can be gigabytes.

use std::collections::{BTreeMap, BTreeSet};

use faer::{Mat, Side};
use serde::{Deserialize, Serialize};

use super::{EmbedError, WIDTH, WordVector};

/// The lookup key of a transcript word: without leading and trailing
/// characters that are not letters or digits ("Hello," -> "Hello").
pub fn key(word: &str) -> &str {
    word.trim_matches(|c: char| !c.is_alphanumeric())
}

/// The corpus's words reduced to [`WIDTH`] dimensions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StaticVectors {
    /// Dimensions of the source file's vectors.
    pub source_dim: usize,
    /// Principal components kept (min(WIDTH, source_dim, train words - 1));
    /// the vectors are zero past them.
    pub components: usize,
    /// Variance of the kept components over the train words' total variance.
    pub explained_variance: f64,
    /// Distinct train-split keys found in the file (the PCA's sample).
    pub train_words: usize,
    /// Lookup key -> reduced vector, for every corpus key the file has.
    pub vectors: BTreeMap<String, Vec<f32>>,
}

/// What [`StaticVectors::fit`] needs: the file and which keys matter.
pub struct StaticFit<'a> {
    /// The vectors file's text.
    pub text: &'a str,
    /// Name of the file, for messages.
    pub file: &'a str,
    /// Lookup keys of the training split's words.
    pub train: BTreeSet<String>,
    /// Lookup keys of every corpus word (train included).
    pub corpus: BTreeSet<String>,
}

/// Try the key as written, then lower-cased.
fn lookup<'m, V>(map: &'m BTreeMap<String, V>, k: &str) -> Option<&'m V> {
    map.get(k).or_else(|| map.get(&k.to_lowercase()))
}

impl StaticVectors {
    pub fn fit(fit: &StaticFit<'_>) -> Result<Self, EmbedError> {
        let bad = |line: usize, why: String| {
            EmbedError::Model(format!("{}: line {line}: {why}", fit.file))
        };
        let lower: BTreeSet<String> = fit.corpus.iter().map(|c| c.to_lowercase()).collect();
        let mut raw: BTreeMap<String, Vec<f64>> = BTreeMap::new();
        let mut dim = 0;
        for (n, line) in fit.text.lines().enumerate() {
            let mut parts = line.split_ascii_whitespace();
            let Some(word) = parts.next() else { continue };
            let values: Vec<&str> = parts.collect();
            // word2vec / fastText headers: "<count> <dim>".
            if n == 0 && values.len() == 1 && word.parse::<u64>().is_ok() {
                continue;
            }
            if dim == 0 {
                dim = values.len();
                if dim == 0 {
                    return Err(bad(n + 1, "a word without a vector".into()));
                }
            } else if values.len() != dim {
                return Err(bad(
                    n + 1,
                    format!("{} values where earlier lines have {dim}", values.len()),
                ));
            }
            if !(fit.corpus.contains(word) || lower.contains(word)) || raw.contains_key(word) {
                continue;
            }
            let v: Vec<f64> = values
                .iter()
                .map(|s| s.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| bad(n + 1, format!("not a number: {e}")))?;
            raw.insert(word.to_string(), v);
        }
        let train: Vec<&Vec<f64>> = fit.train.iter().filter_map(|k| lookup(&raw, k)).collect();
        if train.len() < 2 {
            return Err(EmbedError::Model(format!(
                "{}: {} of the training split's {} words have a vector; the PCA needs at least 2",
                fit.file,
                train.len(),
                fit.train.len()
            )));
        }
        let n = train.len() as f64;
        let mean: Vec<f64> = (0..dim)
            .map(|j| train.iter().map(|v| v[j]).fold(0.0, |a, b| a + b) / n)
            .collect();
        let cov = Mat::from_fn(dim, dim, |i, j| {
            train
                .iter()
                .map(|v| (v[i] - mean[i]) * (v[j] - mean[j]))
                .fold(0.0, |a, b| a + b)
                / (n - 1.0)
        });
        let eig = cov
            .self_adjoint_eigen(Side::Lower)
            .map_err(|e| EmbedError::Model(format!("{}: PCA failed: {e:?}", fit.file)))?;
        let (u, s) = (eig.U(), eig.S());
        // faer sorts eigenvalues ascending: the largest are last.
        let components = WIDTH.min(dim).min(train.len() - 1);
        let order: Vec<usize> = (0..components).map(|k| dim - 1 - k).collect();
        let total: f64 = (0..dim).map(|k| s[k].max(0.0)).fold(0.0, |a, b| a + b);
        let kept: f64 = order.iter().map(|&k| s[k].max(0.0)).fold(0.0, |a, b| a + b);
        // A component's sign is arbitrary: make its largest entry positive,
        // so the same file gives the same vectors on any machine.
        let axes: Vec<Vec<f64>> = order
            .iter()
            .map(|&k| {
                let col: Vec<f64> = (0..dim).map(|i| u[(i, k)]).collect();
                let big = col
                    .iter()
                    .copied()
                    .fold(0.0f64, |m, x| if x.abs() > m.abs() { x } else { m });
                let sign = if big < 0.0 { -1.0 } else { 1.0 };
                col.iter().map(|x| x * sign).collect()
            })
            .collect();
        let project = |v: &Vec<f64>| -> Vec<f32> {
            let mut out = vec![0.0f32; WIDTH];
            for (o, axis) in out.iter_mut().zip(&axes) {
                *o = axis
                    .iter()
                    .zip(v.iter().zip(&mean))
                    .map(|(a, (x, m))| a * (x - m))
                    .fold(0.0, |acc, t| acc + t) as f32;
            }
            out
        };
        let vectors = fit
            .corpus
            .iter()
            .filter_map(|k| lookup(&raw, k).map(|v| (k.clone(), project(v))))
            .collect();
        Ok(StaticVectors {
            source_dim: dim,
            components,
            explained_variance: if total > 0.0 { kept / total } else { 0.0 },
            train_words: train.len(),
            vectors,
        })
    }

    /// The vector of one transcript word (zeros, not known, when the file
    /// has none; a word without letters or digits is zeros and known).
    pub fn word(&self, word: &str) -> WordVector {
        let k = key(word);
        if k.is_empty() {
            return WordVector {
                tokens: Vec::new(),
                vector: vec![0.0; WIDTH],
                known: true,
            };
        }
        match self.vectors.get(k) {
            Some(v) => WordVector {
                tokens: vec![k.to_string()],
                vector: v.clone(),
                known: true,
            },
            None => WordVector {
                tokens: vec![k.to_string()],
                vector: vec![0.0; WIDTH],
                known: false,
            },
        }
    }
}
