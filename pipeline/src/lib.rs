//! The gesture pipeline: stage graph, fingerprints, manifests, atomic
//! writes, rayon scheduling, progress, and the commands of the `gesture` CLI.

pub mod align_tools;
pub mod config;
pub mod dae_eval;
pub mod embeddings;
pub mod error;
pub mod evaluate;
pub mod failures;
pub mod faults;
pub mod fsutil;
pub mod graph;
pub mod hashes;
pub mod inspect;
pub mod lock;
pub mod manifest;
pub mod parquet_io;
pub mod preview;
pub mod progress;
pub mod runner;
pub mod stages;
pub mod status;
pub mod synthesize;
pub mod tools;

pub use config::Config;
pub use error::PipelineError;
