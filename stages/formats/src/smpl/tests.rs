use super::*;
use crate::npz::{NpyData, read};

fn array(shape: &[usize], v: Vec<f64>) -> NpyArray {
    NpyArray {
        shape: shape.to_vec(),
        data: NpyData::F64(v),
    }
}

/// An AMASS-style SMPL-H file of `frames` frames.
fn smplh(frames: usize) -> Npz {
    let mut n = Npz::default();
    n.set("poses", array(&[frames, 156], vec![0.1; frames * 156]));
    n.set("trans", array(&[frames, 3], vec![0.0; frames * 3]));
    n.set("betas", array(&[16], vec![0.0; 16]));
    n.set("mocap_framerate", array(&[], vec![120.0]));
    n
}

#[test]
fn joint_names_and_trees_follow_the_smplx_package() {
    assert_eq!(Body::SmplX.joints().len(), 55);
    let h = Body::SmplH.joints();
    assert_eq!(h.len(), 52);
    assert_eq!((h[21], h[22]), ("right_wrist", "left_index1"));
    let p = Body::SmplH.parents();
    assert_eq!(p[22], Some(20), "left_index1 hangs from left_wrist");
    assert_eq!(p[37], Some(21), "right_index1 hangs from right_wrist");
    let x = Body::SmplX.parents();
    assert_eq!(x[22], Some(15), "the jaw hangs from the head");
    for (i, parent) in x.iter().enumerate().skip(1) {
        assert!(parent.is_some_and(|q| q < i), "{i}");
    }
}

#[test]
fn an_amass_smplh_file_reads_and_bad_ones_name_the_key() {
    let m = parse_motion(smplh(4)).unwrap();
    assert_eq!((m.body, m.frames, m.fps), (Body::SmplH, 4, 120.0));
    let mut n = smplh(4);
    n.set("trans", array(&[3, 3], vec![0.0; 9]));
    let e = parse_motion(n).unwrap_err().to_string();
    assert!(e.starts_with("trans: shape [3, 3]"), "{e}");
    let mut n = smplh(2);
    let mut poses = vec![0.0; 2 * 156];
    poses[156 + 7] = f64::NAN;
    n.set("poses", array(&[2, 156], poses));
    let e = parse_motion(n).unwrap_err().to_string();
    assert!(e.starts_with("poses[1]: value NaN"), "{e}");
    let mut n = smplh(2);
    n.set("poses", array(&[2, 72], vec![0.0; 144]));
    let e = parse_motion(n).unwrap_err().to_string();
    assert!(e.contains("72 values per frame"), "{e}");
    let mut n = smplh(2);
    n.arrays.retain(|(k, _)| k != "mocap_framerate");
    let e = parse_motion(n).unwrap_err().to_string();
    assert!(e.contains("missing frame rate"), "{e}");
}

#[test]
fn the_beat2_take_is_smplx_at_30_fps() {
    let t = "the_beat2_take_is_smplx_at_30_fps";
    let Some(path) = gesture_test_support::fixture(t, "beat2-take/2_scott_0_1_1.npz") else {
        return;
    };
    let m = parse_motion(read(&std::fs::read(path).unwrap()).unwrap()).unwrap();
    assert_eq!((m.body, m.frames, m.fps), (Body::SmplX, 1906, 30.0));
    assert_eq!(
        (m.poses.len(), m.trans.len(), m.betas.len()),
        (1906 * 165, 1906 * 3, 300)
    );
    assert_eq!(m.npz.require("model").unwrap().as_str(), Some("smplx2020"));
}

#[test]
fn a_body_model_reads_its_tree_and_refuses_a_bad_one() {
    let mut n = Npz::default();
    n.set("v_template", array(&[4, 3], vec![0.0; 12]));
    n.set("shapedirs", array(&[4, 3, 2], vec![0.0; 24]));
    n.set("J_regressor", array(&[3, 4], vec![0.25; 12]));
    n.set(
        "kintree_table",
        NpyArray {
            shape: vec![2, 3],
            data: NpyData::I64(vec![4294967295, 0, 1, 0, 1, 2]),
        },
    );
    let m = parse_body_model(&n).unwrap();
    assert_eq!((m.vertices, m.joints, m.components), (4, 3, 2));
    assert_eq!(m.parents, [None, Some(0), Some(1)]);
    n.set(
        "kintree_table",
        NpyArray {
            shape: vec![2, 3],
            data: NpyData::I64(vec![-1, 2, 0, 0, 1, 2]),
        },
    );
    let e = parse_body_model(&n).unwrap_err().to_string();
    assert!(e.starts_with("kintree_table"), "{e}");
    n.set("J_regressor", array(&[3, 5], vec![0.0; 15]));
    let e = parse_body_model(&n).unwrap_err().to_string();
    assert!(e.starts_with("J_regressor: shape [3, 5]"), "{e}");
}

/// A take in Seamless Interaction's SMPL-H form: the pose in f32 parts (the
/// body and hands as (frames, joints, 3), as its loaders find them),
/// `smplh:is_valid` one flag per frame (frame 0 invalid), no frame-rate key.
fn seamless(frames: usize) -> Npz {
    let mut n = Npz::default();
    for (k, (key, width)) in SEAMLESS_POSE.iter().enumerate() {
        let v = (0..frames * width)
            .map(|i| (k * 1000 + i) as f32 * 1e-3)
            .collect();
        let shape = if k == 0 {
            vec![frames, *width]
        } else {
            vec![frames, width / 3, 3]
        };
        n.set(
            key,
            NpyArray {
                shape,
                data: NpyData::F32(v),
            },
        );
    }
    n.set(
        SEAMLESS_TRANSLATION,
        NpyArray {
            shape: vec![frames, 3],
            data: NpyData::F32((0..frames * 3).map(|i| (i / 3) as f32).collect()),
        },
    );
    n.set(
        SEAMLESS_VALID,
        NpyArray {
            shape: vec![frames],
            data: NpyData::Bool((0..frames).map(|f| f > 0).collect()),
        },
    );
    n
}

#[test]
fn seamless_smplh_parts_read_as_poses_and_write_back_in_parts() {
    let m = parse_motion(seamless(3)).unwrap();
    assert_eq!((m.body, m.frames, m.fps), (Body::SmplH, 3, SEAMLESS_FPS));
    assert_eq!(m.poses.len(), 3 * 156);
    // Frame 1: global_orient's values 3..6, then body_pose's from 1063.
    assert!((m.poses[156] - 0.003).abs() < 1e-7);
    assert!((m.poses[156 + 3] - 1.063).abs() < 1e-6);
    assert_eq!(m.trans[4], 1.0);
    assert_eq!(valid_frames(&m), Some(vec![false, true, true]));
    // Written back at 5 frames: the parts in f32 and their own shapes, every
    // frame valid, no `poses`.
    let out = motion_npz(
        Some(&m),
        m.body,
        5,
        30.0,
        vec![0.25; 5 * 156],
        vec![1.0; 15],
    )
    .unwrap();
    assert!(out.get("poses").is_none() && out.get("trans").is_none());
    let body = out.get("smplh:body_pose").unwrap();
    assert_eq!(body.shape, [5, 21, 3]);
    assert!(matches!(&body.data, NpyData::F32(v) if v.iter().all(|&x| x == 0.25)));
    assert_eq!(out.get("smplh:global_orient").unwrap().shape, [5, 3]);
    let valid = out.get(SEAMLESS_VALID).unwrap();
    assert!(matches!(&valid.data, NpyData::Bool(v) if v.len() == 5 && v.iter().all(|&x| x)));
    let back = parse_motion(out).unwrap();
    assert_eq!(back.frames, 5);
    assert!(back.trans.iter().all(|&t| t == 1.0));
    // It has no rate key: any rate but 30 Hz is refused.
    let e = motion_npz(Some(&m), m.body, 5, 20.0, vec![0.0; 5 * 156], vec![0.0; 15])
        .unwrap_err()
        .to_string();
    assert!(e.contains("no frame rate"), "{e}");
    // The mean take keeps the form, one frame, averaged over the valid frames.
    let one = mean_take(&m, vec![0.0; 156]).unwrap();
    assert_eq!(one.npz.get(SEAMLESS_VALID).unwrap().shape, [1]);
    assert_eq!(
        one.npz.get("smplh:left_hand_pose").unwrap().shape,
        [1, 15, 3]
    );
    assert_eq!(one.trans, [1.5, 1.5, 1.5]);
    let mut short = seamless(3);
    short.set(
        "smplh:left_hand_pose",
        NpyArray {
            shape: vec![2, 45],
            data: NpyData::F32(vec![0.0; 90]),
        },
    );
    let e = parse_motion(short).unwrap_err().to_string();
    assert!(e.starts_with("smplh:left_hand_pose: shape [2, 45]"), "{e}");
    let mut scalar = seamless(3);
    scalar.set("smplh:body_pose", array(&[], vec![1.0]));
    let e = parse_motion(scalar).unwrap_err().to_string();
    assert!(e.contains("a scalar"), "{e}");
    let e = parse_motion(seamless(0)).unwrap_err().to_string();
    assert!(e.contains("no frames"), "{e}");
}

#[test]
fn amass_aliases_follow_poses_and_betas_are_never_per_frame() {
    // An AMASS SMPL-X (stage II) take of one frame: `pose_body` repeats part
    // of `poses`, `betas` is (1, 10), `mocap_time_length` a scalar.
    let mut n = Npz::default();
    n.set("poses", array(&[1, 165], vec![0.0; 165]));
    n.set("trans", array(&[1, 3], vec![0.0; 3]));
    n.set("betas", array(&[1, 10], vec![0.5; 10]));
    n.set("pose_body", array(&[1, 63], vec![0.0; 63]));
    n.set("pose_jaw", array(&[1, 3], vec![0.0; 3]));
    n.set("mocap_frame_rate", array(&[], vec![120.0]));
    n.set("mocap_time_length", array(&[], vec![1.0 / 120.0]));
    let m = parse_motion(n).unwrap();
    let poses: Vec<f64> = (0..4 * 165).map(|i| (i % 165) as f64 * 1e-3).collect();
    let out = motion_npz(Some(&m), m.body, 4, 30.0, poses, vec![0.0; 12]).unwrap();
    let body = out.get("pose_body").unwrap();
    assert_eq!(body.shape, [4, 63]);
    let v = body.to_f64().unwrap();
    assert!(
        (v[0] - 0.003).abs() < 1e-12 && (v[63] - 0.003).abs() < 1e-12,
        "joint 1 starts at value 3"
    );
    let jaw = out.get("pose_jaw").unwrap().to_f64().unwrap();
    assert!((jaw[0] - 0.066).abs() < 1e-12, "the jaw is joint 22");
    assert_eq!(out.get("betas").unwrap().shape, [1, 10]);
    assert_eq!(
        out.get("mocap_time_length").unwrap().to_f64().unwrap(),
        [4.0 / 30.0]
    );
}
