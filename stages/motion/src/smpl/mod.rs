//! SMPL-family geometry: rest joints from a body model shaped by the betas,
//! forward kinematics of axis-angle poses (as the smplx package's
//! `lbs` / `batch_rigid_transform` place the joints), and SMPL motion <->
//! BVH on the body's own skeleton (`gesture convert`).
//!
//! Units: the body model and `trans` are in metres, the BVH in centimetres
//! (as the GENEA BVH files and our evaluation use them).

pub mod grid;

use gesture_formats::bvh::{Bvh, Channel, Joint};
use gesture_formats::smpl::{BodyModel, SmplMotion};

use crate::geometry::fk::{local_rotation, local_translation};
use crate::geometry::rotation::{self, IDENTITY, Quat};

/// Centimetres per metre: SMPL lengths to BVH lengths.
pub const CM_PER_M: f64 = 100.0;
/// The BVH rotation channels we write, in order (intrinsic Z, X, Y, as the
/// GENEA 2020 files use).
const ROTATION: [Channel; 3] = [Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];

/// Rest-pose joint positions (m) of `model` shaped by `betas`: `J_regressor ·
/// (v_template + shapedirs · betas)`. The betas fill the first components, up
/// to the shape ones (300 in an SMPL-X 2020 model, whose next 100 are
/// expressions, taken at zero here: in the smplx package they also shift the
/// face's regressed joints, the jaw and the eyes, a little).
pub fn rest_joints(model: &BodyModel, betas: &[f64]) -> Vec<[f64; 3]> {
    let k = model.components;
    let shape = if k > 300 { 300 } else { k };
    let n = betas.len().min(shape);
    let mut shaped = model.v_template.clone();
    for (i, v) in shaped.iter_mut().enumerate() {
        let dirs = &model.shapedirs[i * k..i * k + n];
        *v += dirs.iter().zip(betas).map(|(d, b)| d * b).sum::<f64>();
    }
    (0..model.joints)
        .map(|j| {
            let w = &model.j_regressor[j * model.vertices..(j + 1) * model.vertices];
            [0, 1, 2].map(|a| {
                w.iter()
                    .enumerate()
                    .map(|(v, x)| x * shaped[v * 3 + a])
                    .sum()
            })
        })
        .collect()
}

/// Global joint positions (m) of one frame: `pose` the axis-angle of every
/// joint (rad, 3 per joint), `trans` the root translation. The poses are the
/// joints' full local rotations, as AMASS and BEAT2 store them; the smplx
/// package's default (`flat_hand_mean=False`) would add the body model's
/// mean hand pose to the finger joints, which is not done here. Each joint sits at
/// its parent's position plus its parent's global rotation applied to its
/// rest offset from the parent; the root at its rest position plus `trans`.
pub fn joint_positions(
    rest: &[[f64; 3]],
    parents: &[Option<usize>],
    pose: &[f64],
    trans: [f64; 3],
) -> Vec<[f64; 3]> {
    let mut global: Vec<(Quat, [f64; 3])> = Vec::with_capacity(rest.len());
    for (j, parent) in parents.iter().enumerate() {
        let local = rotation::expmap_to_quat([pose[3 * j], pose[3 * j + 1], pose[3 * j + 2]]);
        let entry = match parent {
            None => (local, [0, 1, 2].map(|a| rest[j][a] + trans[a])),
            Some(p) => {
                let (pr, pp) = global[*p];
                let offset = [0, 1, 2].map(|a| rest[j][a] - rest[*p][a]);
                let t = rotation::rotate(pr, offset);
                (rotation::mul(pr, local), [0, 1, 2].map(|a| pp[a] + t[a]))
            }
        };
        global.push(entry);
    }
    global.into_iter().map(|(_, p)| p).collect()
}

/// The joints in depth-first order from the root (the order a BVH lists
/// them), as indices into `parents`.
fn depth_first(parents: &[Option<usize>]) -> Vec<usize> {
    fn visit(j: usize, parents: &[Option<usize>], out: &mut Vec<usize>) {
        out.push(j);
        for c in (0..parents.len()).filter(|&c| parents[c] == Some(j)) {
            visit(c, parents, out);
        }
    }
    let mut out = Vec::with_capacity(parents.len());
    for root in (0..parents.len()).filter(|&j| parents[j].is_none()) {
        visit(root, parents, &mut out);
    }
    out
}

/// `motion` as a BVH on its body's skeleton (`rest`: the joints' rest
/// positions, m, e.g. from [`rest_joints`]): every joint of the body under
/// its smplx name, offsets from the rest positions in cm, the root with
/// position channels (rest position + `trans`), each joint's axis-angle as
/// intrinsic Z-X-Y Euler angles (degrees, each frame's solution nearest the
/// last one's). A leaf gets an End Site half its own offset further on, so
/// that viewers draw its bone.
pub fn to_bvh(motion: &SmplMotion, rest: &[[f64; 3]]) -> Bvh {
    let names = motion.body.joints();
    let parents = motion.body.parents();
    let order = depth_first(&parents);
    let mut position_in_bvh = vec![0; names.len()];
    for (b, &j) in order.iter().enumerate() {
        position_in_bvh[j] = b;
    }
    let mut joints = Vec::with_capacity(order.len());
    let mut first_channel = 0;
    for &j in &order {
        let offset = match parents[j] {
            None => rest[j].map(|x| x * CM_PER_M),
            Some(p) => [0, 1, 2].map(|a| (rest[j][a] - rest[p][a]) * CM_PER_M),
        };
        let mut channels = Vec::new();
        if parents[j].is_none() {
            channels.extend([Channel::Xposition, Channel::Yposition, Channel::Zposition]);
        }
        channels.extend(ROTATION);
        let leaf = !parents.contains(&Some(j));
        joints.push(Joint {
            name: names[j].to_string(),
            parent: parents[j].map(|p| position_in_bvh[p]),
            offset,
            first_channel,
            end_site: leaf.then(|| offset.map(|x| x / 2.0)),
            channels,
        });
        first_channel += joints.last().map_or(0, |jt: &Joint| jt.channels.len());
    }
    let width = first_channel;
    let mut values = vec![0f32; motion.frames * width];
    let mut last = vec![[0.0; 3]; names.len()];
    let axes = [2, 0, 1];
    for f in 0..motion.frames {
        let row = &mut values[f * width..(f + 1) * width];
        for (b, &j) in order.iter().enumerate() {
            let mut ch = joints[b].first_channel;
            if parents[j].is_none() {
                for a in 0..3 {
                    row[ch + a] = (motion.trans[f * 3 + a] * CM_PER_M) as f32;
                }
                ch += 3;
            }
            let r = &motion.poses[(f * names.len() + j) * 3..][..3];
            let q = rotation::expmap_to_quat([r[0], r[1], r[2]]);
            let e = rotation::quat_to_euler(q, &axes, last[j]);
            last[j] = e;
            for (a, v) in e.iter().enumerate() {
                row[ch + a] = *v as f32;
            }
        }
    }
    Bvh {
        joints,
        frame_time: 1.0 / motion.fps,
        motion: values,
    }
}

/// The axis-angle poses (rad, `[frame][joint][axis]`) and root translation
/// (m) of a BVH for the joints `names` (a body's, in `poses` order): each
/// joint found in the BVH by name gets its local rotation, the others the
/// identity; `trans` is the root's position channels (its OFFSET holds the
/// body's rest root, as [`to_bvh`] writes it). The local rotations are the
/// SMPL ones only for a BVH whose rest pose is the body's, as `to_bvh`
/// writes; a BVH of another skeleton with SMPL names converts, but its
/// rotations keep that skeleton's rest frames. None when the BVH has no joint
/// of those names at all.
pub fn from_bvh(b: &Bvh, names: &[&str]) -> Option<(Vec<f64>, Vec<f64>)> {
    let found: Vec<Option<usize>> = names.iter().map(|n| b.joint_index(n)).collect();
    if found.iter().all(Option::is_none) {
        return None;
    }
    let mut poses = Vec::with_capacity(b.num_frames() * names.len() * 3);
    let mut trans = Vec::with_capacity(b.num_frames() * 3);
    for f in 0..b.num_frames() {
        let frame = b.frame(f);
        for j in &found {
            let q = j.map_or(IDENTITY, |j| local_rotation(&b.joints[j], frame));
            // The canonical axis-angle (angle in [0, pi]), as SMPL files hold it.
            poses.extend(rotation::quat_to_expmap(q));
        }
        let root = &b.joints[0];
        let at = local_translation(root, frame);
        trans.extend([0, 1, 2].map(|a| (at[a] - root.offset[a]) / CM_PER_M));
    }
    Some((poses, trans))
}

#[cfg(test)]
mod tests;
