//! Rotations and forward kinematics: Euler angles in any channel order,
//! quaternions, exponential maps, slerp, and joint transforms of a skeleton.
//!
//! Owns: the rotation math (all in f64) and the BVH conventions for turning
//! channel values into transforms. Must not touch tables or files, nor choose
//! joints or frame rates (that is [`crate::motion`]). Reads the skeleton
//! types of [`gesture_formats::bvh`].

pub mod fk;
pub mod rotation;
