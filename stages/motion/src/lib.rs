//! Motion: geometry, the frame grid, and the demo corpus's motion model.
//!
//! Owns: [`geometry`] (rotations, exponential maps, forward kinematics over
//! a BVH skeleton), [`motion`] (joint selection, BVH <-> exponential maps on
//! the frame grid, the inverse path), [`demo_motion`] (the procedural motion
//! of the demo corpus), [`smpl`] (SMPL-X / SMPL-H rest joints, forward
//! kinematics, SMPL motion <-> BVH, and SMPL motion on the frame grid), [`source`]
//! (a recording's motion file, BVH or SMPL `.npz`, as the stages read it).
//!
//! Builds on `gesture-core`, `gesture-formats` (BVH) and `gesture-signal`
//! (Savitzky-Golay). May not touch: tables (Arrow), networks, files.
//! Inside: `geometry` is a leaf; `motion` and `demo_motion` use it; `smpl`
//! uses both; `source` sits on top of `motion` and `smpl`.

pub mod demo_motion;
pub mod geometry;
pub mod motion;
pub mod smpl;
pub mod source;
