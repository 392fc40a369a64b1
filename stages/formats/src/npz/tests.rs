use super::*;

fn f32s(shape: &[usize], v: Vec<f32>) -> NpyArray {
    NpyArray {
        shape: shape.to_vec(),
        data: NpyData::F32(v),
    }
}

fn sample() -> Npz {
    let mut n = Npz::default();
    n.set(
        "poses",
        f32s(&[2, 3], vec![0.5, -1.0, 2.25, 0.0, 1e-7, -3.5]),
    );
    n.set(
        "trans",
        NpyArray {
            shape: vec![2, 3],
            data: NpyData::F64(vec![0.1, 0.2, 0.3, 0.4, 0.5, 0.6]),
        },
    );
    n.set(
        "gender",
        NpyArray {
            shape: vec![],
            data: NpyData::Str {
                values: vec!["neutral".into()],
                width: 7,
                unicode: true,
            },
        },
    );
    n.set(
        "mocap_frame_rate",
        NpyArray {
            shape: vec![],
            data: NpyData::I32(vec![30]),
        },
    );
    n
}

#[test]
fn written_archives_read_back_equal_in_their_order() {
    let n = sample();
    let back = read(&write(&n).unwrap()).unwrap();
    assert_eq!(back, n);
    let keys: Vec<&str> = back.arrays.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(keys, ["poses", "trans", "gender", "mocap_frame_rate"]);
    assert_eq!(back.require("gender").unwrap().as_str(), Some("neutral"));
    assert_eq!(
        back.require("mocap_frame_rate").unwrap().to_f64(),
        Some(vec![30.0])
    );
}

#[test]
fn headers_pad_to_64_bytes_as_numpy_writes_them() {
    let b = npy::to_bytes(&f32s(&[1906, 165], vec![0.0; 1906 * 165]));
    let header_len = usize::from(u16::from_le_bytes([b[8], b[9]]));
    assert_eq!((10 + header_len) % 64, 0);
    let header = std::str::from_utf8(&b[10..10 + header_len]).unwrap();
    assert!(
        header.starts_with("{'descr': '<f4', 'fortran_order': False, 'shape': (1906, 165), }"),
        "{header}"
    );
    assert!(header.ends_with('\n'));
    let one = npy::to_bytes(&f32s(&[3], vec![1.0, 2.0, 3.0]));
    assert!(String::from_utf8_lossy(&one).contains("'shape': (3,), }"));
}

#[test]
fn bad_archives_and_members_name_what_is_wrong() {
    let bytes = write(&sample()).unwrap();
    let e = read(&bytes[..bytes.len() / 2]).unwrap_err().to_string();
    assert!(e.contains("not a readable .npz"), "{e}");
    let e = read(b"hello").unwrap_err().to_string();
    assert!(e.contains("not a readable .npz"), "{e}");
    // A member cut short: the array's values are missing.
    let mut n = Npz::default();
    n.set("poses", f32s(&[2, 3], vec![0.0; 6]));
    let mut member = npy::to_bytes(n.get("poses").unwrap());
    member.truncate(member.len() - 4);
    let e = npy::parse(&member).unwrap_err().to_string();
    assert!(e.contains("data") && e.contains("truncated"), "{e}");
    let e = prefix(
        npy::parse(b"\x93NUMPY\x01\x00\x05\x00{'de").unwrap_err(),
        "poses.npy",
    );
    assert!(e.to_string().starts_with("poses.npy: header"), "{e}");
    // Members not decoded here are kept raw, byte for byte, and are no
    // numbers: big-endian, Fortran order, complex, pickled objects.
    for (from, to) in [
        ("<f4", ">f4"),
        ("False", "True "),
        ("<f4", "<c8"),
        ("<f4", "|O8"),
    ] {
        let mut b = npy::to_bytes(&f32s(&[1], vec![1.0]));
        let at = b
            .windows(from.len())
            .position(|w| w == from.as_bytes())
            .unwrap();
        b.splice(at..at + from.len(), to.bytes());
        let a = npy::parse(&b).unwrap();
        assert!(matches!(a.data, NpyData::Raw { .. }), "{to}");
        assert_eq!((a.to_f64(), npy::to_bytes(&a)), (None, b), "{to}");
    }
    // Integers of every width, written back in their own.
    for (descr, bytes, want) in [
        ("<i2", vec![0xff, 0xff, 0x02, 0x00], vec![-1, 2]),
        (
            "<u4",
            vec![0xff, 0xff, 0xff, 0xff, 1, 0, 0, 0],
            vec![4294967295, 1],
        ),
        ("|i1", vec![0x80, 0x7f], vec![-128, 127]),
    ] {
        let a = NpyArray {
            shape: vec![2],
            data: NpyData::Int {
                values: want.clone(),
                descr: descr.into(),
            },
        };
        let member = npy::to_bytes(&a);
        assert!(member.ends_with(&bytes), "{descr}");
        assert_eq!(npy::parse(&member).unwrap(), a, "{descr}");
    }
    let e = sample().require("betas").unwrap_err().to_string();
    assert!(e.contains("betas") && e.contains("poses, trans"), "{e}");
}

/// BEAT2's SMPL-X take as its authors saved it (numpy, stored members).
#[test]
fn the_beat2_take_reads_with_its_shapes_and_types() {
    let t = "the_beat2_take_reads_with_its_shapes_and_types";
    let Some(path) = gesture_test_support::fixture(t, "beat2-take/2_scott_0_1_1.npz") else {
        return;
    };
    let bytes = std::fs::read(path).unwrap();
    let n = read(&bytes).unwrap();
    let keys: Vec<&str> = n.arrays.iter().map(|(k, _)| k.as_str()).collect();
    assert_eq!(
        keys,
        [
            "betas",
            "poses",
            "expressions",
            "trans",
            "model",
            "gender",
            "mocap_frame_rate"
        ]
    );
    let poses = n.require("poses").unwrap();
    assert_eq!(poses.shape, [1906, 165]);
    assert!(matches!(poses.data, NpyData::F32(_)));
    assert_eq!(n.require("trans").unwrap().shape, [1906, 3]);
    assert!(matches!(
        n.require("expressions").unwrap().data,
        NpyData::F64(_)
    ));
    assert_eq!(n.require("betas").unwrap().shape, [300]);
    assert_eq!(n.require("model").unwrap().as_str(), Some("smplx2020"));
    assert_eq!(n.require("gender").unwrap().as_str(), Some("neutral"));
    let rate = n.require("mocap_frame_rate").unwrap();
    assert_eq!(
        (rate.descr(), rate.to_f64()),
        ("<i4".into(), Some(vec![30.0]))
    );
    // Written back, every member is byte for byte numpy's.
    let again = read(&write(&n).unwrap()).unwrap();
    assert_eq!(again, n);
    let mut zip = zip::ZipArchive::new(Cursor::new(&bytes[..])).unwrap();
    for (key, array) in &n.arrays {
        let mut theirs = Vec::new();
        zip.by_name(&format!("{key}.npy"))
            .unwrap()
            .read_to_end(&mut theirs)
            .unwrap();
        assert!(
            npy::to_bytes(array) == theirs,
            "{key}.npy differs from numpy's"
        );
    }
}

/// numpy's own writers, stored (`np.savez`) and deflated
/// (`np.savez_compressed`), every dtype read here: equal values.
#[test]
fn numpy_archives_read_with_numpy_values() {
    let t = "numpy_archives_read_with_numpy_values";
    let Some(python) = gesture_test_support::python_with(t, &["numpy"]) else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("gesture-npz-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = "import numpy as np, sys\n\
        a = dict(poses=np.arange(12, dtype='<f4').reshape(3, 4) / 7, trans=np.linspace(-1, 1, 6).reshape(2, 3),\n\
                 n=np.int64(-5), k=np.arange(3, dtype='<i4'), flag=np.array([True, False]),\n\
                 gender=np.array('female'), name=np.array(b'smplh'), u=np.arange(4, dtype='u1'))\n\
        np.savez(sys.argv[1] + '/stored.npz', **a)\n\
        np.savez_compressed(sys.argv[1] + '/deflated.npz', **a)\n\
        print(repr(a['trans'].ravel().tolist()))\n";
    let o = std::process::Command::new(python)
        .args(["-c", script])
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for f in ["stored.npz", "deflated.npz"] {
        let n = read(&std::fs::read(dir.join(f)).unwrap()).unwrap();
        let poses = n.require("poses").unwrap();
        assert_eq!(poses.shape, [3, 4]);
        let want: Vec<f64> = (0..12).map(|i| f64::from(i as f32 / 7.0)).collect();
        assert_eq!(poses.to_f64().unwrap(), want, "{f}");
        // Python's repr of a float round-trips, as Rust's Debug does.
        let trans = n.require("trans").unwrap().to_f64().unwrap();
        let printed = String::from_utf8_lossy(&o.stdout);
        assert_eq!(format!("{trans:?}"), printed.trim(), "{f}");
        assert_eq!(n.require("n").unwrap().to_f64(), Some(vec![-5.0]));
        assert_eq!(n.require("k").unwrap().data, NpyData::I32(vec![0, 1, 2]));
        assert_eq!(
            n.require("flag").unwrap().data,
            NpyData::Bool(vec![true, false])
        );
        assert_eq!(n.require("gender").unwrap().as_str(), Some("female"));
        assert_eq!(n.require("name").unwrap().as_str(), Some("smplh"));
        assert_eq!(n.require("u").unwrap().data, NpyData::U8(vec![0, 1, 2, 3]));
    }
    let _ = std::fs::remove_dir_all(&dir);
}
