use super::*;
use crate::geometry::fk::global_positions;
use gesture_formats::npz::{NpyArray, NpyData, Npz};
use gesture_formats::smpl::{Body, parse_motion};

/// A deterministic pseudo-random stream in [-1, 1).
fn noise(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed
        .wrapping_mul(6364136223846793005)
        .wrapping_add(1442695040888963407);
    move || {
        s = s
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((s >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// A made-up SMPL-H rest skeleton (m): each joint 10 cm from its parent in
/// a direction of its own.
fn rest_skeleton(body: Body) -> Vec<[f64; 3]> {
    let parents = body.parents();
    let mut r = noise(7);
    let mut rest: Vec<[f64; 3]> = Vec::new();
    for p in &parents {
        let d = [r(), r(), r()];
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        let base = p.map_or([0.0, 0.9, 0.0], |p| rest[p]);
        rest.push([0, 1, 2].map(|a| base[a] + 0.1 * d[a] / n));
    }
    rest
}

/// An SMPL-H motion of `frames` random poses (angles up to 2.5 rad).
fn random_motion(frames: usize) -> SmplMotion {
    let mut r = noise(11);
    let poses: Vec<f64> = (0..frames * 156).map(|_| 1.4 * r()).collect();
    let trans: Vec<f64> = (0..frames * 3).map(|_| 0.5 * r()).collect();
    let mut npz = Npz::default();
    let f64s = |shape: &[usize], v: Vec<f64>| NpyArray {
        shape: shape.to_vec(),
        data: NpyData::F64(v),
    };
    npz.set("poses", f64s(&[frames, 156], poses));
    npz.set("trans", f64s(&[frames, 3], trans));
    npz.set("mocap_framerate", f64s(&[], vec![60.0]));
    parse_motion(npz).unwrap()
}

#[test]
fn rest_joints_regress_the_shaped_template() {
    // Two vertices, two joints, two shape components.
    let model = BodyModel {
        vertices: 2,
        joints: 2,
        v_template: vec![0.0, 1.0, 0.0, 1.0, 1.0, 0.0],
        shapedirs: vec![
            1.0, 0.0, 0.0, 0.0, 0.0, 0.0, // vertex 0: x moves with beta 0
            0.0, 0.0, 0.0, 2.0, 0.0, 0.0, // vertex 1: y with beta 1, doubled
        ],
        components: 2,
        j_regressor: vec![1.0, 0.0, 0.5, 0.5],
        parents: vec![None, Some(0)],
    };
    let j = rest_joints(&model, &[0.5, 0.25]);
    assert_eq!(j[0], [0.5, 1.0, 0.0]);
    assert_eq!(j[1], [0.75, 1.25, 0.0]);
    // More betas than components: the extra ones are ignored.
    assert_eq!(rest_joints(&model, &[0.5, 0.25, 9.0]), j);
}

#[test]
fn a_bent_chain_places_its_joints() {
    // Root at (0, 1, 0), child 1 m along x, grandchild 1 m further.
    let rest = [[0.0, 1.0, 0.0], [1.0, 1.0, 0.0], [2.0, 1.0, 0.0]];
    let parents = [None, Some(0), Some(1)];
    let quarter = std::f64::consts::FRAC_PI_2;
    // The root turned a quarter about z, the child another quarter.
    let pose = [0.0, 0.0, quarter, 0.0, 0.0, quarter, 0.0, 0.0, 0.0];
    let p = joint_positions(&rest, &parents, &pose, [0.0, 0.0, 2.0]);
    let want = [[0.0, 1.0, 2.0], [0.0, 2.0, 2.0], [-1.0, 2.0, 2.0]];
    for (a, b) in p.iter().zip(want) {
        for k in 0..3 {
            assert!((a[k] - b[k]).abs() < 1e-12, "{p:?}");
        }
    }
}

#[test]
fn the_bvh_of_a_motion_places_every_joint_where_smpl_does() {
    let m = random_motion(20);
    let rest = rest_skeleton(m.body);
    let b = to_bvh(&m, &rest);
    assert_eq!(b.joints.len(), 52);
    assert_eq!(b.num_frames(), 20);
    assert!((b.fps() - 60.0).abs() < 1e-9);
    // Written and read back, the same file.
    let text = gesture_formats::bvh::write(&b);
    assert_eq!(gesture_formats::bvh::parse(&text).unwrap(), b);
    let names = m.body.joints();
    let parents = m.body.parents();
    let mut worst: f64 = 0.0;
    for f in 0..m.frames {
        let ours = joint_positions(
            &rest,
            &parents,
            &m.poses[f * 156..(f + 1) * 156],
            [m.trans[f * 3], m.trans[f * 3 + 1], m.trans[f * 3 + 2]],
        );
        let bvh = global_positions(&b, f);
        for (j, name) in names.iter().enumerate() {
            let k = b.joint_index(name).unwrap();
            for a in 0..3 {
                worst = worst.max((bvh[k][a] / CM_PER_M - ours[j][a]).abs());
            }
        }
    }
    // The BVH holds f32 degrees and centimetres: 1e-4 m is the README's bound.
    assert!(worst < 1e-4, "worst {worst:e} m");
    println!("BVH vs SMPL forward kinematics: worst {worst:e} m");
}

#[test]
fn bvh_back_to_poses_gives_the_source_rotations() {
    let m = random_motion(20);
    let rest = rest_skeleton(m.body);
    let b = to_bvh(&m, &rest);
    let (poses, trans) = from_bvh(&b, &m.body.joints()).unwrap();
    let mut worst: f64 = 0.0;
    for (i, chunk) in poses.chunks(3).enumerate() {
        let src = &m.poses[i * 3..i * 3 + 3];
        let a = rotation::expmap_to_quat([chunk[0], chunk[1], chunk[2]]);
        let b = rotation::expmap_to_quat([src[0], src[1], src[2]]);
        worst = worst.max(rotation::angle_between(a, b));
        // Angles under pi come back as the same vector.
        for k in 0..3 {
            assert!((chunk[k] - src[k]).abs() < 1e-5, "{i}: {chunk:?} {src:?}");
        }
    }
    assert!(worst < 1e-5, "{worst:e} rad");
    for (t, s) in trans.iter().zip(&m.trans) {
        assert!((t - s).abs() < 1e-6);
    }
    assert!(from_bvh(&b, &["no_such_joint"]).is_none());
}

/// The smplx package's joint placement (`lbs.batch_rigid_transform`: 4x4
/// transforms chained down the tree, rotations from scipy's rotation
/// vectors) in numpy, on random SMPL-H poses: equal to 1e-12 m.
#[test]
fn joint_positions_match_smplx_batch_rigid_transform_in_numpy() {
    let t = "joint_positions_match_smplx_batch_rigid_transform_in_numpy";
    let Some(python) = gesture_test_support::python_with(t, &["numpy", "scipy"]) else {
        return;
    };
    let m = random_motion(5);
    let rest = rest_skeleton(m.body);
    let parents = m.body.parents();
    let list = |v: &mut dyn Iterator<Item = f64>| {
        v.map(|x| format!("{x:?}")).collect::<Vec<_>>().join(" ")
    };
    let input = format!(
        "{}\n{}\n{}\n{}\n",
        list(&mut rest.iter().flatten().copied()),
        parents
            .iter()
            .map(|p| p.map_or(-1, |p| p as i64).to_string())
            .collect::<Vec<_>>()
            .join(" "),
        list(&mut m.poses.iter().copied()),
        list(&mut m.trans.iter().copied()),
    );
    let script = r#"
import sys, numpy as np
from scipy.spatial.transform import Rotation
lines = sys.stdin.read().split("\n")
rest = np.array(lines[0].split(), float).reshape(-1, 3)
parents = [int(p) for p in lines[1].split()]
poses = np.array(lines[2].split(), float).reshape(-1, len(parents), 3)
trans = np.array(lines[3].split(), float).reshape(-1, 3)
out = []
for pose, tr in zip(poses, trans):
    rel = rest.copy()
    rel[1:] -= rest[parents[1:]]
    chain = []
    for j, p in enumerate(parents):
        m = np.eye(4)
        m[:3, :3] = Rotation.from_rotvec(pose[j]).as_matrix()
        m[:3, 3] = rel[j]
        chain.append(m if p < 0 else chain[p] @ m)
    out.extend((np.stack([c[:3, 3] for c in chain]) + tr).ravel())
print(" ".join(repr(float(x)) for x in out))
"#;
    let mut child = std::process::Command::new(python)
        .args(["-c", script])
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    use std::io::Write as _;
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success());
    let theirs: Vec<f64> = String::from_utf8_lossy(&o.stdout)
        .split_whitespace()
        .map(|x| x.parse().unwrap())
        .collect();
    assert_eq!(theirs.len(), 5 * 52 * 3);
    let mut worst: f64 = 0.0;
    for f in 0..5 {
        let ours = joint_positions(
            &rest,
            &parents,
            &m.poses[f * 156..(f + 1) * 156],
            [m.trans[f * 3], m.trans[f * 3 + 1], m.trans[f * 3 + 2]],
        );
        for (i, x) in ours.iter().flatten().enumerate() {
            worst = worst.max((x - theirs[f * 156 + i]).abs());
        }
    }
    println!("against numpy: worst {worst:e} m");
    assert!(worst < 1e-12, "worst {worst:e} m");
}

#[test]
fn grid_exp_maps_come_from_the_axis_angles_and_go_back_to_them() {
    use crate::geometry::rotation::{angle_between, expmap_to_quat};
    use grid::{UPPER_BODY, mean_pose, poses_from_grid, sample_on_grid, select_joints};
    let m = random_motion(40);
    let names: Vec<String> = UPPER_BODY.map(String::from).to_vec();
    let joints = select_joints(m.body, &names).unwrap();
    assert_eq!(joints[0], 3, "spine1 is poses joint 3");
    let e = select_joints(m.body, &["Spine".into()])
        .unwrap_err()
        .to_string();
    assert!(e.contains("joint 'Spine' is not an smplh joint"), "{e}");
    // At the source rate every grid frame is a source frame: the same rotations.
    let g = sample_on_grid(&m, &joints, m.fps, grid::grid_frames(&m, m.fps));
    assert_eq!(g.frames, 40);
    let w = 52 * 3;
    let at = |v: &[f64], i: usize| expmap_to_quat([v[i], v[i + 1], v[i + 2]]);
    for f in 0..40 {
        for (s, &j) in joints.iter().enumerate() {
            let d = angle_between(
                at(&m.poses, f * w + j * 3),
                at(&g.expmap, (f * joints.len() + s) * 3),
            );
            assert!(d < 1e-12, "frame {f} joint {j}: {d}");
        }
        assert!((g.root_position[f][1] - m.trans[f * 3 + 1] * CM_PER_M).abs() < 1e-12);
    }
    // And back: canonical axis-angles equal to the source's (angles below pi).
    let rest = mean_pose(&m);
    assert_eq!(rest.len(), w);
    let back = poses_from_grid(&rest, &joints, &g.expmap, m.fps, m.fps, 40).unwrap();
    for f in 0..40 {
        for j in 0..52 {
            let want = if joints.contains(&j) {
                &m.poses[f * w + j * 3..][..3]
            } else {
                &rest[j * 3..][..3]
            };
            for x in 0..3 {
                assert!(
                    (back[f * w + j * 3 + x] - want[x]).abs() < 1e-12,
                    "frame {f} joint {j}"
                );
            }
        }
    }
    // Half-way between two grid frames: the slerp midpoint.
    let half = poses_from_grid(&rest, &joints, &g.expmap, m.fps, 2.0 * m.fps, 3).unwrap();
    let j = joints[0];
    let (a, b, mid) = (
        at(&m.poses, j * 3),
        at(&m.poses, w + j * 3),
        at(&half, w + j * 3),
    );
    assert!((angle_between(a, mid) - angle_between(mid, b)).abs() < 1e-9);
    assert!(poses_from_grid(&rest, &joints, &g.expmap[..5], m.fps, m.fps, 1).is_err());
}
