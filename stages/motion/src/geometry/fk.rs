//! Local joint transforms from BVH channel values, and forward kinematics.
//!
//! A joint's local transform is a translation (its OFFSET plus any position
//! channels, in the file's unit, usually cm) followed by its rotation (the
//! rotation channels as intrinsic Euler angles in listed order, degrees).
//! Global position of a joint = parent's global transform applied to that
//! translation.

use crate::geometry::rotation::{self, Axis, IDENTITY, Quat};
use gesture_formats::bvh::{Bvh, Channel, Joint};

/// The rotation axes of a joint's channels in order, and where their values
/// sit in a frame (absolute channel indices).
pub fn rotation_channels(joint: &Joint) -> Vec<(Axis, usize)> {
    joint
        .channels
        .iter()
        .enumerate()
        .filter_map(|(i, c)| {
            let axis = match c {
                Channel::Xrotation => 0,
                Channel::Yrotation => 1,
                Channel::Zrotation => 2,
                _ => return None,
            };
            Some((axis, joint.first_channel + i))
        })
        .collect()
}

/// Local rotation of `joint` in a frame's channel values.
pub fn local_rotation(joint: &Joint, frame: &[f32]) -> Quat {
    let mut q = IDENTITY;
    for (axis, ch) in rotation_channels(joint) {
        q = rotation::mul(
            q,
            rotation::axis_quat(axis, f64::from(frame[ch]).to_radians()),
        );
    }
    q
}

/// Local translation of `joint`: OFFSET plus its position channels.
pub fn local_translation(joint: &Joint, frame: &[f32]) -> [f64; 3] {
    let mut t = joint.offset;
    for (i, c) in joint.channels.iter().enumerate() {
        let axis = match c {
            Channel::Xposition => 0,
            Channel::Yposition => 1,
            Channel::Zposition => 2,
            _ => continue,
        };
        t[axis] += f64::from(frame[joint.first_channel + i]);
    }
    t
}

/// Global rotation and position of every joint in one frame.
pub fn global_transforms(b: &Bvh, frame: &[f32]) -> Vec<(Quat, [f64; 3])> {
    transforms_where(b, frame, |_| true)
}

/// Global transforms of the joints `wanted` accepts, which must include the
/// ancestors of each (see [`chain_mask`]); the others are left at the
/// identity at the origin. Parents precede children in `b.joints`.
fn transforms_where(
    b: &Bvh,
    frame: &[f32],
    wanted: impl Fn(usize) -> bool,
) -> Vec<(Quat, [f64; 3])> {
    let mut out: Vec<(Quat, [f64; 3])> = Vec::with_capacity(b.joints.len());
    for (i, j) in b.joints.iter().enumerate() {
        if !wanted(i) {
            out.push((IDENTITY, [0.0; 3]));
            continue;
        }
        let (pr, pp) = j.parent.map_or((IDENTITY, [0.0; 3]), |p| out[p]);
        let t = rotation::rotate(pr, local_translation(j, frame));
        let pos = [pp[0] + t[0], pp[1] + t[1], pp[2] + t[2]];
        out.push((rotation::mul(pr, local_rotation(j, frame)), pos));
    }
    out
}

/// Global position of every joint in frame `i`.
pub fn global_positions(b: &Bvh, i: usize) -> Vec<[f64; 3]> {
    global_transforms(b, b.frame(i))
        .into_iter()
        .map(|(_, p)| p)
        .collect()
}

/// The joints forward kinematics must visit to place `targets` (joint
/// indices): the targets, their ancestors and the root.
pub fn chain_mask(b: &Bvh, targets: &[usize]) -> Vec<bool> {
    let mut mask = vec![false; b.joints.len()];
    if let Some(root) = mask.first_mut() {
        *root = true;
    }
    for &t in targets {
        let mut j = Some(t);
        while let Some(i) = j.filter(|&i| !mask[i] || i == t) {
            mask[i] = true;
            j = b.joints[i].parent;
        }
    }
    mask
}

/// Global positions in frame `i` of the joints `mask` marks (from
/// [`chain_mask`]; the others at the origin): the same values as
/// [`global_positions`] at the cost of the few joints an evaluation uses
/// rather than the whole skeleton (ZEGGS: 14 of 75 joints).
pub fn masked_positions(b: &Bvh, i: usize, mask: &[bool]) -> Vec<[f64; 3]> {
    transforms_where(b, b.frame(i), |j| mask[j])
        .into_iter()
        .map(|(_, p)| p)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_formats::bvh::parse;

    const ARM: &str = "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Arm\n {\n  OFFSET 10 0 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT Hand\n  {\n   OFFSET 5 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   End Site\n   {\n    OFFSET 1 0 0\n   }\n  }\n }\n}\nMOTION\nFrames: 2\nFrame Time: 0.05\n0 0 0 0 0 0 0 0 0 0 0 0\n1 2 3 90 0 0 0 0 0 -90 0 0\n";

    #[test]
    fn rest_pose_positions_are_summed_offsets() {
        let b = parse(ARM).unwrap();
        assert_eq!(
            global_positions(&b, 0),
            vec![[0.0; 3], [10.0, 0.0, 0.0], [15.0, 0.0, 0.0]]
        );
    }

    #[test]
    fn rotations_and_root_translation_compose_down_the_chain() {
        let b = parse(ARM).unwrap();
        let p = global_positions(&b, 1);
        // Root moved to (1,2,3) and turned 90 deg about Z: the arm points along +Y.
        let want = [[1.0, 2.0, 3.0], [1.0, 12.0, 3.0], [1.0, 17.0, 3.0]];
        for (a, w) in p.iter().zip(want) {
            assert!((0..3).all(|k| (a[k] - w[k]).abs() < 1e-9), "{p:?}");
        }
    }

    #[test]
    fn masked_positions_place_the_chain_of_the_targets_as_full_fk_does() {
        let b = parse(ARM).unwrap();
        let mask = chain_mask(&b, &[1]);
        assert_eq!(mask, vec![true, true, false]);
        assert_eq!(chain_mask(&b, &[2, 1]), vec![true; 3]);
        let (full, part) = (global_positions(&b, 1), masked_positions(&b, 1, &mask));
        assert_eq!(full[..2], part[..2]);
        assert_eq!(part[2], [0.0; 3]);
    }
}
