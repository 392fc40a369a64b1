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

/// A take in Seamless Interaction's SMPL-H form: the pose in f32 parts,
/// `smplh:is_valid` one flag per frame, no frame-rate key.
fn seamless(frames: usize) -> Npz {
    let mut n = Npz::default();
    for (k, (key, width)) in SEAMLESS_POSE.iter().enumerate() {
        let v = (0..frames * width)
            .map(|i| (k * 1000 + i) as f32 * 1e-3)
            .collect();
        n.set(
            key,
            NpyArray {
                shape: vec![frames, *width],
                data: NpyData::F32(v),
            },
        );
    }
    n.set(
        SEAMLESS_TRANSLATION,
        NpyArray {
            shape: vec![frames, 3],
            data: NpyData::F32(vec![0.5; frames * 3]),
        },
    );
    n.set(
        "smplh:is_valid",
        NpyArray {
            shape: vec![frames],
            data: NpyData::Bool(vec![true; frames]),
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
    assert!((m.trans[4] - 0.5).abs() < 1e-7);
    // Written back at 5 frames: the parts in f32, is_valid held, no `poses`.
    let out = motion_npz(
        Some(&m),
        m.body,
        5,
        30.0,
        vec![0.25; 5 * 156],
        vec![1.0; 15],
    );
    assert!(out.get("poses").is_none() && out.get("trans").is_none());
    let body = out.get("smplh:body_pose").unwrap();
    assert_eq!(body.shape, [5, 63]);
    assert!(matches!(&body.data, NpyData::F32(v) if v.iter().all(|&x| x == 0.25)));
    assert_eq!(out.get("smplh:is_valid").unwrap().shape, [5]);
    let back = parse_motion(out).unwrap();
    assert_eq!(back.frames, 5);
    assert!(back.trans.iter().all(|&t| t == 1.0));
    // The mean take keeps the form, one frame.
    let one = mean_take(&m, vec![0.0; 156]);
    assert_eq!(one.npz.get("smplh:is_valid").unwrap().shape, [1]);
    assert_eq!(one.npz.get("smplh:left_hand_pose").unwrap().shape, [1, 45]);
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
}
