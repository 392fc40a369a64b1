//! The CLI's commands beside `run`: each reads a build (or files) through
//! the engine and the stage adapters.

pub mod align_tools;
pub mod convert;
pub mod dae_eval;
pub mod embeddings;
pub mod evaluate;
pub mod inspect;
pub mod leaderboard;
pub mod preview;
pub mod synthesize;
pub mod tools;
