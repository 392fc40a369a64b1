//! The stage graph's nodes: what each stage reads, how its shards are
//! planned and made.
//!
//! A stage is a [`StageDef`]: a name, a code version, an [`Output`] (a
//! table of shards, or a fitted artifact), typed references to its upstream
//! stages and its typed params. [`StageDef::plan`] lists the shards with
//! their named [`Inputs`] (each input's fingerprint goes into the shard's
//! key); [`StageDef::run`] makes one table shard and [`StageDef::fit`] one
//! artifact, by calling the pure functions of `gesture-stages`. Everything
//! else (keys, skipping, files, manifests, threads) is the runner's.
//!
//! Stages never see the configuration: [`bind`] extracts a stage's params
//! from it once, and those params (hashed into every key) are all the
//! stage's code can read. One file per stage adapter lives beside this one;
//! the shared planners are in [`plan`], the list of stages in [`registry`],
//! the list of models in [`models`].

pub mod align;
pub mod align_model;
pub mod audio_features;
pub mod audio_stats;
pub mod dae_codes;
pub mod dae_model;
pub mod embedder;
pub mod embedding_stats;
pub mod eval_data;
pub mod evaluate;
pub mod evaluate_card;
pub mod evaluate_diversity;
pub mod evaluate_report;
pub mod evaluate_uncertainty;
pub mod fgd_model;
pub mod flow_model;
pub mod gesture_model;
pub mod ingest;
pub mod lexicon;
pub mod model_data;
pub mod models;
pub mod motion;
pub mod motion_stats;
pub mod plan;
pub mod predict;
pub mod registry;
pub mod render;
pub mod ridge_model;
pub mod segment;
pub mod spacy_model;
pub mod text_features;
pub mod word_embeddings;

pub use crate::engine::stage::*;
