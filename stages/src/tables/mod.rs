//! The stage functions: each a pure function from input tables (Arrow record
//! batches), the bytes or parsed values the caller read for one shard, and
//! typed params, to an output table ([`gesture_core::ShardOutput`]).
//!
//! | module | stage: tables in -> table out |
//! |---|---|
//! | [`ingest`] | `ingest`: corpus files -> `recordings` |
//! | [`segment`] | `segment`: `recordings` -> `sentences` |
//! | [`lexicon_table`] | `lexicon`: `sentences` -> `lexicon` |
//! | [`motion_table`] | `motion`: `sentences` + BVH -> `motion`; `motion_stats`: `motion` (train) -> `motion_stats` |
//! | [`word_embeddings`] | `word_embeddings`: `sentences` + a provider ([`gesture_embed`]) -> `word_embeddings`; `embedding_stats`: `word_embeddings` (train) -> `embedding_stats` |
//! | [`text_features`] | `text_features`: `sentences` + `alignments` + `word_embeddings` -> `text_features` |
//! | [`audio_features`] | `audio_features`: `sentences` + audio -> `audio_features`; `audio_stats`: `audio_features` (train) -> `audio_stats` |
//!
//! (The `align` stage lives with its aligner in `gesture-align`.)
//!
//! Owns: the rows, columns and metadata of each table (their schemas are in
//! `gesture_schemas`), each stage's `VERSION` and summary line. Built on
//! `formats`, `signal`, `geometry`, `motion` and `lexicon`. Must not touch
//! files, caching or threads (the `gesture-pipeline` crate owns those), nor
//! reimplement a building block: parsing, DSP and rotation math stay in their
//! folders.

pub mod audio_features;
pub mod ingest;
pub mod lexicon_table;
pub mod motion_table;
pub mod segment;
pub mod text_features;
pub mod word_embeddings;
