//! File formats of a corpus: readers (and writers, where the pipeline emits
//! the format) from bytes or text to plain Rust values.
//!
//! Owns: the syntax of each format and errors that name the line or field.
//! Must not touch tables (no Arrow), the file system (callers pass the bytes)
//! or the meaning of the values: resampling, rotations and sentence rules are
//! the business of `signal`, `geometry` and `tables`. Uses only
//! [`gesture_core::error`] (and, for `.npz`, the `zip` crate's container).

pub mod bvh;
pub mod npz;
pub mod smpl;
pub mod textgrid;
pub mod transcript;
pub mod wav;
