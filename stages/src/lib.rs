//! Pipeline stages as pure functions from input tables to output tables.
//!
//! A stage is a pure function from input tables (Arrow record batches) and
//! typed params to output tables; it knows nothing about files, caching or
//! threads: the `gesture-pipeline` crate owns those. This crate owns the
//! stage functions that are not a building block's own ([`tables`]:
//! `ingest`, `segment`, `lexicon`, `motion`, `audio_features`,
//! `word_embeddings`, `text_features` and their stats) and re-exports the
//! building blocks under one roof, so that the pipeline names one crate.
//!
//! The building blocks are crates of their own, in folders beside this
//! crate's `src/`; cargo enforces that their dependencies run one way:
//!
//! | crate | owns | builds on |
//! |---|---|---|
//! | `gesture-core` ([`error`], [`output`], [`columns`], [`rng`], [`gemm`]) | the shared vocabulary | - |
//! | `gesture-formats` ([`formats`]) | BVH, WAV, TextGrid, transcripts (bytes <-> values) | core |
//! | `gesture-signal` ([`signal`]) | resampling, MFCC, pitch, energy, Savitzky-Golay | core |
//! | `gesture-motion` ([`geometry`], [`motion`], [`demo_motion`]) | rotations, forward kinematics, the frame grid, the demo motion | core, formats, signal |
//! | `gesture-lexicon` ([`lexicon`]) | phone set, normalisation, CMUdict, letter-to-sound, pronunciations, alignments as read downstream | core |
//! | `gesture-align` ([`align`]) | the GMM-HMM forced aligner | core, formats, signal, lexicon |
//! | `gesture-text` ([`text`]) | phone questions, syllables, text features, the vectoriser | core, lexicon |
//! | `gesture-embed` ([`embed`]) | spaCy's tok2vec in Rust, static vectors + PCA | core |
//! | `gesture-nn` ([`models`], [`dae`], [`gesture`], [`step_bench`]) | burn networks, the training loop, the DAE and gesture fits | core, motion, signal, text |
//! | `gesture-eval` ([`eval`], [`preview`]) | objective measures, plots, previews | core, formats, motion, nn |
//!
//! Nothing in these crates reads files or caches results, and shards are
//! scheduled by the pipeline (inside a stage, only the aligner's training
//! splits its own work with rayon, bit-identical at any thread count).

pub mod tables;

pub use gesture_align as align;
pub use gesture_core::{InputError, Issue, Severity, ShardOutput};
pub use gesture_core::{columns, error, gemm, output, rng};
pub use gesture_embed as embed;
pub use gesture_eval::{eval, preview};
pub use gesture_formats as formats;
pub use gesture_lexicon as lexicon;
pub use gesture_motion::{demo_motion, geometry, motion};
pub use gesture_nn::{dae, gesture, models, step_bench};
pub use gesture_signal as signal;
pub use gesture_text as text;
