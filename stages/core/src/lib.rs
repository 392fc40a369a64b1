//! The shared vocabulary of the stage crates.
//!
//! Owns: [`error`] (input errors and issues, the form every stage reports
//! bad input in), [`output`] (a table shard and its stats), [`columns`]
//! (Arrow column helpers), [`rng`] (the seeded generator every fit uses) and
//! [`gemm`] (single-threaded and two-core matrix products).
//!
//! May not touch: any other gesture crate (this is the bottom of the
//! graph), files, threads beyond [`gemm::par_gemm`]'s fixed split.

pub mod columns;
pub mod error;
pub mod gemm;
pub mod output;
pub mod rng;

pub use error::{InputError, Issue, Severity};
pub use output::ShardOutput;
