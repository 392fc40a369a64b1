//! `gesture convert` on the real BEAT2 take: SMPL-X npz -> BVH on the body's
//! skeleton (read by Python's `bvh` package; every joint where SMPL forward
//! kinematics puts it, to 1e-4 m) and back to an npz of the source's keys,
//! shapes and dtypes with its rotations to 1e-5 rad. The licence-gated SMPL-X
//! body model is never here: the test writes a small one of the same form.

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use gesture_formats::npz::{self, NpyArray, NpyData, Npz};
use gesture_formats::smpl::{self, Body};
use gesture_motion::geometry::{fk, rotation};
use gesture_motion::smpl as geometry;
use gesture_test_support as support;

mod smpl_support;
use smpl_support::body_model;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn gesture(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN).args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `gesture convert INPUT -o OUTPUT FLAG VALUE`, which must succeed.
fn convert(input: &Path, output: &Path, flag: &str, value: &Path) {
    let o = gesture(&[
        "convert".as_ref(),
        input.as_os_str(),
        "-o".as_ref(),
        output.as_os_str(),
        flag.as_ref(),
        value.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_beat2_take_converts_to_bvh_and_back() {
    let t = "a_beat2_take_converts_to_bvh_and_back";
    let Some(fx) = support::fixtures_with(t, &["beat2-take"]) else {
        return;
    };
    let source = fx.join("beat2-take/2_scott_0_1_1.npz");
    let dir = tempfile::tempdir().unwrap();
    let model_path = dir.path().join("SMPLX_TEST.npz");
    fs::write(&model_path, npz::write(&body_model()).unwrap()).unwrap();
    let bvh_path = dir.path().join("take.bvh");
    convert(&source, &bvh_path, "--body-model", &model_path);

    // Every joint where SMPL's forward kinematics puts it.
    let motion = smpl::parse_motion(npz::read(&fs::read(&source).unwrap()).unwrap()).unwrap();
    let model = smpl::parse_body_model(&body_model()).unwrap();
    let rest = geometry::rest_joints(&model, &motion.betas);
    let b = gesture_formats::bvh::parse(&fs::read_to_string(&bvh_path).unwrap()).unwrap();
    assert_eq!((b.joints.len(), b.num_frames()), (55, 1906));
    let names = Body::SmplX.joints();
    let parents = Body::SmplX.parents();
    let mut worst: f64 = 0.0;
    for f in (0..motion.frames).step_by(7) {
        let pose = &motion.poses[f * 165..(f + 1) * 165];
        let trans = [0, 1, 2].map(|a| motion.trans[f * 3 + a]);
        let want = geometry::joint_positions(&rest, &parents, pose, trans);
        let got = fk::global_positions(&b, f);
        for (j, name) in names.iter().enumerate() {
            let k = b.joint_index(name).unwrap();
            for a in 0..3 {
                worst = worst.max((got[k][a] / geometry::CM_PER_M - want[j][a]).abs());
            }
        }
    }
    println!("BVH joints against SMPL forward kinematics: worst {worst:e} m");
    assert!(worst < 1e-4, "worst {worst:e} m");

    // Python's bvh package reads it: 55 joints, every frame, 30 fps.
    if let Some(py) = support::python_with(t, &["bvh"]) {
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/check_bvh.py");
        let o = Command::new(&py)
            .arg(&script)
            .arg(&bvh_path)
            .arg(&bvh_path)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let report: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let r = &report[bvh_path.to_str().unwrap()];
        assert_eq!(r["problems"], serde_json::json!([]), "{r}");
        assert_eq!(r["frames"], 1906);
        assert!(
            (r["frame_time"].as_f64().unwrap() * 30.0 - 1.0).abs() < 1e-9,
            "{r}"
        );
    }

    // And back, like the source: its keys, shapes and dtypes, its rotations.
    let back_path = dir.path().join("back.npz");
    convert(&bvh_path, &back_path, "--like", &source);
    let src = npz::read(&fs::read(&source).unwrap()).unwrap();
    let back = npz::read(&fs::read(&back_path).unwrap()).unwrap();
    let keys = |n: &Npz| -> Vec<(String, Vec<usize>, String)> {
        n.arrays
            .iter()
            .map(|(k, a)| (k.clone(), a.shape.clone(), a.descr()))
            .collect()
    };
    assert_eq!(keys(&back), keys(&src));
    for k in [
        "betas",
        "expressions",
        "model",
        "gender",
        "mocap_frame_rate",
    ] {
        assert_eq!(back.get(k), src.get(k), "{k}");
    }
    let (p0, p1) = (
        src.get("poses").unwrap().to_f64().unwrap(),
        back.get("poses").unwrap().to_f64().unwrap(),
    );
    let mut worst: f64 = 0.0;
    for (a, b) in p0.chunks(3).zip(p1.chunks(3)) {
        let qa = rotation::expmap_to_quat([a[0], a[1], a[2]]);
        let qb = rotation::expmap_to_quat([b[0], b[1], b[2]]);
        worst = worst.max(rotation::angle_between(qa, qb));
    }
    println!("round trip: worst rotation {worst:e} rad");
    assert!(worst < 1e-5, "{worst:e} rad");
    let (t0, t1) = (
        src.get("trans").unwrap().to_f64().unwrap(),
        back.get("trans").unwrap().to_f64().unwrap(),
    );
    let worst_t = t0
        .iter()
        .zip(&t1)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(worst_t < 1e-6, "trans {worst_t:e} m");
}

#[test]
fn convert_names_what_is_missing_or_wrong() {
    let dir = tempfile::tempdir().unwrap();
    let motion = dir.path().join("m.npz");
    let mut n = Npz::default();
    n.set(
        "poses",
        NpyArray {
            shape: vec![2, 156],
            data: NpyData::F64(vec![0.0; 312]),
        },
    );
    n.set(
        "trans",
        NpyArray {
            shape: vec![2, 3],
            data: NpyData::F64(vec![0.0; 6]),
        },
    );
    n.set(
        "mocap_framerate",
        NpyArray {
            shape: vec![],
            data: NpyData::F64(vec![60.0]),
        },
    );
    fs::write(&motion, npz::write(&n).unwrap()).unwrap();
    let out = dir.path().join("m.bvh");
    let fail = |args: &[&std::ffi::OsStr], want: &str| {
        let o = gesture(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{args:?}: {}", stderr(&o));
    };
    fail(
        &[
            "convert".as_ref(),
            motion.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        "--body-model",
    );
    // The SMPL-X test model for an SMPL-H motion.
    let model = dir.path().join("x.npz");
    fs::write(&model, npz::write(&body_model()).unwrap()).unwrap();
    fail(
        &[
            "convert".as_ref(),
            motion.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
            "--body-model".as_ref(),
            model.as_os_str(),
        ],
        "not the smplh model",
    );
    let bytes = fs::read(&motion).unwrap();
    let cut = dir.path().join("cut.npz");
    fs::write(&cut, &bytes[..bytes.len() / 2]).unwrap();
    fail(
        &[
            "convert".as_ref(),
            cut.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ],
        "cut.npz: not a readable .npz",
    );
    fail(
        &[
            "convert".as_ref(),
            motion.as_os_str(),
            "-o".as_ref(),
            dir.path().join("x.txt").as_os_str(),
        ],
        "'.npz' -> '.txt'",
    );
    assert!(!out.exists());
}

/// `--like` keeps the reference's 1-D keys whole even when their length is
/// the take's frame count (300 betas, a 300-frame take), and cuts its
/// per-frame keys to the BVH's length in their own dtype.
#[test]
fn like_keeps_betas_of_a_take_as_long_as_they_are() {
    let dir = tempfile::tempdir().unwrap();
    let frames = 300;
    let f = |shape: &[usize], v: Vec<f64>| NpyArray {
        shape: shape.to_vec(),
        data: NpyData::F64(v),
    };
    let mut n = Npz::default();
    n.set(
        "betas",
        f(&[300], (0..300).map(|i| 0.01 * i as f64).collect()),
    );
    n.set("poses", f(&[frames, 165], vec![0.05; frames * 165]));
    n.set("trans", f(&[frames, 3], vec![0.0; frames * 3]));
    n.set(
        "expressions",
        NpyArray {
            shape: vec![frames, 2],
            data: NpyData::F32((0..frames * 2).map(|i| i as f32).collect()),
        },
    );
    n.set(
        "mocap_frame_rate",
        NpyArray {
            shape: vec![],
            data: NpyData::I32(vec![30]),
        },
    );
    let source = dir.path().join("s.npz");
    fs::write(&source, npz::write(&n).unwrap()).unwrap();
    let model = dir.path().join("x.npz");
    fs::write(&model, npz::write(&body_model()).unwrap()).unwrap();
    let bvh_path = dir.path().join("s.bvh");
    convert(&source, &bvh_path, "--body-model", &model);
    // The BVH cut to 100 frames, then back like the source.
    let mut b = gesture_formats::bvh::parse(&fs::read_to_string(&bvh_path).unwrap()).unwrap();
    b.motion.truncate(100 * b.channels_per_frame());
    fs::write(&bvh_path, gesture_formats::bvh::write(&b)).unwrap();
    let back = dir.path().join("back.npz");
    convert(&bvh_path, &back, "--like", &source);
    let back = npz::read(&fs::read(&back).unwrap()).unwrap();
    assert_eq!(back.get("betas"), n.get("betas"));
    let e = back.get("expressions").unwrap();
    assert_eq!(e.shape, [100, 2]);
    assert!(matches!(&e.data, NpyData::F32(v) if v[..4] == [0.0, 1.0, 2.0, 3.0]));
    assert_eq!(back.get("poses").unwrap().shape, [100, 165]);
}
