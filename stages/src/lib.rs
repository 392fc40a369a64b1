//! Pipeline stages as pure functions from input tables to output tables.
//!
//! A stage is a pure function from input tables (Arrow record batches) and
//! typed params to output tables; it knows nothing about files, caching or
//! threads: the `gesture-pipeline` crate owns those. This crate owns the
//! stage functions that are not a building block's own ([`tables`]:
//! `ingest`, `segment`, `lexicon`, `motion`, `audio_features`,
//! `word_embeddings`, `text_features` and their stats). The pipeline names
//! each building block's crate itself, so that a change to one block
//! recompiles only what uses it.
//!
//! The building blocks are crates of their own, in folders beside this
//! crate's `src/`; cargo enforces that their dependencies run one way:
//!
//! | crate | owns | builds on |
//! |---|---|---|
//! | `gesture-core` (`error`, `output`, `columns`, `rng`, `gemm`) | the shared vocabulary | - |
//! | `gesture-formats` | BVH, WAV, TextGrid, transcripts (bytes <-> values) | core |
//! | `gesture-signal` | resampling, MFCC, pitch, energy, Savitzky-Golay | core |
//! | `gesture-motion` (`geometry`, `motion`, `demo_motion`) | rotations, forward kinematics, the frame grid, the demo motion | core, formats, signal |
//! | `gesture-lexicon` | phone set, normalisation, CMUdict, letter-to-sound, pronunciations, alignments as read downstream | core |
//! | `gesture-align` | the GMM-HMM forced aligner | core, formats, signal, lexicon |
//! | `gesture-text` | phone questions, syllables, text features, the vectoriser | core, lexicon |
//! | `gesture-embed` | spaCy's tok2vec in Rust, static vectors + PCA | core |
//! | `gesture-nn` (`models`, `dae`, `gesture`, `step_bench`) | burn networks, the training loop, the DAE and gesture fits | core, motion, signal, text |
//! | `gesture-eval` (`eval`, `preview`) | objective measures, plots, previews | core, formats, motion, nn |
//!
//! Nothing in these crates reads files or caches results, and shards are
//! scheduled by the pipeline (inside a stage, only the aligner's training
//! splits its own work with rayon, bit-identical at any thread count).

pub mod tables;
