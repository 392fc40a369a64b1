//! Pipeline stages and their building blocks.
//!
//! A stage is a pure function from input tables (Arrow record batches) and
//! typed params to output tables; it knows nothing about files, caching or
//! threads: the `gesture-pipeline` crate owns those. The building blocks
//! (readers of the corpus's file formats, later DSP, rotations, models) live
//! in their own modules with their own tests.

pub mod align;
pub mod audio;
pub mod audio_features;
pub mod bvh;
pub mod columns;
pub mod demo_motion;
pub mod error;
pub mod fk;
pub mod ingest;
pub mod lexicon;
pub mod lexicon_table;
pub mod motion;
pub mod output;
pub mod rng;
pub mod rotation;
pub mod savgol;
pub mod segment;
pub mod textgrid;
pub mod transcript;
pub mod wav;

pub use error::{InputError, Issue, Severity};
pub use output::ShardOutput;
