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
