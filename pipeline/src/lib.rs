//! The gesture pipeline: the stage graph and the engine that runs it, and
//! the commands of the `gesture` CLI.
//!
//! | folder | owns | may use |
//! |---|---|---|
//! | [`engine`] | the graph, keys and fingerprints, manifests, atomic writes, the build lock, the runner (scheduling, resume, fits), status, progress, the config | [`error`] |
//! | [`stages`] | the graph's nodes: one adapter per stage (what it reads, how its shards are planned and made), the registry | [`engine`] |
//! | [`commands`] | the CLI's tools beside `run`: synthesis, previews, inspection, the aligner's and the evaluation's tools | [`engine`], [`stages`] |
//!
//! The binary (`main.rs`, `cli.rs`) parses arguments and dispatches to these.

pub mod commands;
pub mod engine;
pub mod error;
pub mod stages;

pub use engine::config::Config;
pub use error::PipelineError;
