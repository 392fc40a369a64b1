//! Objective evaluation of motion and pictures of it.
//!
//! Owns: [`eval`] (positions at 20 fps, jerk, acceleration, speed
//! histograms, Hellinger, CCA, the FGD and its encoder's fit, plots) and
//! [`preview`] (stick-figure GIF and PNG previews with a timeline).
//!
//! Builds on `gesture-core`, `gesture-formats`, `gesture-motion` and
//! `gesture-nn` (the FGD encoder's network). May not touch: files, the
//! aligner, the stage functions. Inside: `preview` uses `eval`'s plots, never
//! the reverse.

pub mod eval;
pub mod preview;
