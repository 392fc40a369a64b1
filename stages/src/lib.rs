//! Pipeline stages and their building blocks.
//!
//! A stage is a pure function from input tables (Arrow record batches) and
//! typed params to output tables; it knows nothing about files, caching or
//! threads: the `gesture-pipeline` crate owns those.
//!
//! | folder | owns |
//! |---|---|
//! | [`formats`] | file formats: BVH, WAV, TextGrid, transcripts (bytes <-> values) |
//! | [`signal`] | DSP: resampling, MFCC, YIN pitch, Savitzky-Golay |
//! | [`geometry`] | rotations, exponential maps, forward kinematics |
//! | [`motion`] | joint selection, BVH <-> exponential maps on the frame grid |
//! | [`lexicon`] | phone set, normalisation, CMUdict, letter-to-sound |
//! | [`align`] | the GMM-HMM forced aligner and its `align` stage |
//! | [`models`] | burn models (config, module, forward: the DAE, the FGD encoder, the gesture BiLSTM), their weights format and the training loop |
//! | [`dae`] | the motion representation: scaling, the DAE's training task, encode/decode, `dae_codes`, reconstruction metrics |
//! | [`gesture`] | the gesture model's params, training task over on-the-fly windows, fit and prediction |
//! | [`embed`] | word embeddings: spaCy's tokenizer and tok2vec network in Rust, static vectors + PCA, the `none` provider |
//! | [`eval`] | objective measures of motion (GENEA 2020): positions, jerk, acceleration, speed histograms, Hellinger, CCA |
//! | [`text`] | linguistic features: phone questions, syllables, per-frame text features, the model's input layout and vectoriser |
//! | [`tables`] | the other stages: `ingest`, `segment`, `lexicon`, `motion`, `audio_features`, `word_embeddings`, `text_features` and their stats |
//! | root | shared vocabulary: [`error`], [`output`], [`columns`], [`rng`], [`gemm`] (matrix products); [`demo_motion`], the demo corpus's motion model; [`step_bench`], training-step timing |
//!
//! Dependencies point one way: `formats`, `signal` and `geometry` are leaves
//! (they use only the root vocabulary, and `geometry` the BVH skeleton
//! types); `motion`, `lexicon` and `demo_motion` build on them; `tables` and
//! `align` use all of these, `models` only the root, `dae` builds on
//! `models` and `geometry`, and no building block uses a stage. Nothing in
//! this crate reads files or caches results, and shards are scheduled by the
//! pipeline (inside a stage, only the aligner's training splits its own work
//! with rayon, bit-identical at any thread count).

pub mod align;
pub mod columns;
pub mod dae;
pub mod demo_motion;
pub mod embed;
pub mod error;
pub mod eval;
pub mod formats;
pub mod gemm;
pub mod geometry;
pub mod gesture;
pub mod lexicon;
pub mod models;
pub mod motion;
pub mod output;
pub mod preview;
pub mod rng;
pub mod signal;
pub mod step_bench;
pub mod tables;
pub mod text;

pub use error::{InputError, Issue, Severity};
pub use output::ShardOutput;
