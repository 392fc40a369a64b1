//! SMPL-X corpora end to end: a BEAT2-layout corpus cut from the shared
//! real take runs every stage and renders `.npz` of the takes' form; the
//! motion table's round trip back to axis-angle; a corrupt `.npz` is a
//! failures row; `gesture synthesize` on an SMPL-X build writes `.npz`.

use std::collections::BTreeMap;
use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use gesture_formats::npz::{self, NpyData};
use gesture_formats::smpl::{self, SmplMotion};
use gesture_motion::smpl::grid::{UPPER_BODY, mean_pose, select_joints};
use gesture_test_support as support;

mod smpl_support;
use smpl_support::{beat2_corpus, body_model};

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn gesture(args: &[&std::ffi::OsStr]) -> Output {
    Command::new(BIN)
        .args(args)
        .env_remove("GESTURE_CRASH_AT")
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn read_motion(path: &Path) -> SmplMotion {
    let bytes = fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    smpl::parse_motion(npz::read(&bytes).unwrap()).unwrap()
}

/// Each stage's error rows in its failures table: (stage, file, message).
fn failures(build: &Path) -> Vec<(String, String, String)> {
    use arrow_array::{Array, StringArray};
    let mut out = Vec::new();
    for stage in fs::read_dir(build).unwrap().flatten() {
        let f = stage.path().join("_failures/failures.parquet");
        if !f.is_file() {
            continue;
        }
        let b = gesture_pipeline::engine::parquet_io::read(&f).unwrap();
        let col = |n: &str| {
            b.column_by_name(n)
                .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned())
                .unwrap()
        };
        let (sev, file, msg) = (col("severity"), col("file"), col("message"));
        for r in 0..b.num_rows() {
            if sev.value(r) == "error" {
                let name = stage.file_name().to_string_lossy().into_owned();
                let file = if file.is_null(r) { "" } else { file.value(r) };
                out.push((name, file.to_string(), msg.value(r).to_string()));
            }
        }
    }
    out
}

/// The corpus (4 pieces: train, train, val, test) with a short schedule
/// and the synthetic body model; None when the fixture is missing.
fn corpus(test: &str, dir: &Path) -> Option<(PathBuf, Vec<(String, f64)>)> {
    let fx = support::fixtures_with(test, &["beat2-take"])?;
    let data = dir.join("corpus");
    let pieces = beat2_corpus(
        &fx.join("beat2-take"),
        &data,
        4,
        &["train", "train", "val", "test"],
    );
    let model = dir.join("SMPLX_SYNTHETIC.npz");
    fs::write(&model, npz::write(&body_model()).unwrap()).unwrap();
    fs::write(
        data.join("corpus.toml"),
        format!(
            "[dae]\npretrain_epochs = 2\nfinetune_epochs = 3\n\
             [model]\nwindow = 9\ndense = 32\nhidden = 16\ncontext = 16\nepochs = 3\nstride = 4\n\
             [evaluate.fgd]\nwindow = 30\nepochs = 3\n\
             [embeddings]\nprovider = \"none\"\n\
             [motion]\nbody_model = \"{}\"\n",
            model.display()
        ),
    )
    .unwrap();
    Some((data, pieces))
}

#[test]
fn a_beat2_corpus_runs_every_stage_and_renders_npz_of_its_form() {
    let t = "a_beat2_corpus_runs_every_stage_and_renders_npz_of_its_form";
    let dir = tempfile::tempdir().unwrap();
    let Some((data, pieces)) = corpus(t, dir.path()) else {
        return;
    };
    let build = dir.path().join("build");
    let run = |extra: &[&str]| {
        let mut args: Vec<&std::ffi::OsStr> = vec![
            "run".as_ref(),
            "--data".as_ref(),
            data.as_os_str(),
            "--build".as_ref(),
            build.as_os_str(),
        ];
        args.extend(extra.iter().map(std::ffi::OsStr::new));
        gesture(&args)
    };
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(failures(&build), Vec::new(), "{}", stderr(&o));

    // The split is the CSV's: val is dev.
    let splits: BTreeMap<String, String> = pieces
        .iter()
        .map(|(name, _)| {
            use arrow_array::{Array, StringArray};
            let b = gesture_pipeline::engine::parquet_io::read(
                &build.join(format!("ingest/recordings/{name}.parquet")),
            )
            .unwrap();
            let c = b.column_by_name("split").unwrap();
            let c = c.as_any().downcast_ref::<StringArray>().unwrap();
            (name.clone(), c.value(0).to_string())
        })
        .collect();
    let want: Vec<&str> = vec!["train", "train", "dev", "test"];
    assert_eq!(
        splits.values().map(String::as_str).collect::<Vec<_>>(),
        want
    );

    // render/: one npz per recording, the source's keys, shapes and dtypes,
    // the audio's length at 30 fps.
    for (name, seconds) in &pieces {
        let source = read_motion(&data.join(format!("smplxflame_30/{name}.npz")));
        let out = read_motion(&build.join(format!("render/bvh/{name}.npz")));
        let want = seconds * 30.0;
        assert!(
            (out.frames as f64 - want).abs() <= 1.0,
            "{name}: {} frames for {seconds} s",
            out.frames
        );
        assert_eq!(out.fps, 30.0);
        assert_eq!(out.body, source.body);
        let keys = |m: &SmplMotion| -> Vec<(String, String, usize)> {
            m.npz
                .arrays
                .iter()
                .map(|(k, a)| (k.clone(), a.descr(), a.shape.len()))
                .collect()
        };
        assert_eq!(keys(&out), keys(&source), "{name}");
        // Shapes: per-frame keys with the render's rows, the rest as they are.
        for (k, a) in &source.npz.arrays {
            let mut want = a.shape.clone();
            if a.shape.len() >= 2 && a.shape[0] == source.frames {
                want[0] = out.frames;
            }
            assert_eq!(out.npz.get(k).unwrap().shape, want, "{name}: {k}");
        }
        // The joints the model does not drive hold the reference take's
        // (the first training recording's) mean rotation.
        let reference = read_motion(&data.join(format!("smplxflame_30/{}.npz", pieces[0].0)));
        let mean = mean_pose(&reference);
        let w = 55 * 3;
        for f in [0, out.frames / 2, out.frames - 1] {
            for j in [0, 1, 4, 22, 30] {
                for x in 0..3 {
                    let d = out.poses[f * w + j * 3 + x] - mean[j * 3 + x];
                    assert!(d.abs() < 1e-6, "{name} frame {f} joint {j}: {d}");
                }
            }
        }
        assert_eq!(out.betas, source.betas);
        let expressions = out.npz.get("expressions").unwrap();
        assert_eq!(expressions.shape, [out.frames, 100]);
        assert!(matches!(expressions.data, NpyData::F64(_)));
        assert_eq!(
            out.npz.get("model").unwrap().as_str(),
            source.npz.get("model").unwrap().as_str()
        );
    }
    // Evaluation and its previews on the SMPL-X skeleton (the body model).
    let report = fs::read_to_string(build.join("evaluate/evaluation/report.md")).unwrap();
    assert!(
        report.contains("right_wrist"),
        "the smplx joints are evaluated: {report}"
    );
    let previews = fs::read_dir(build.join("evaluate/evaluation"))
        .unwrap()
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with("preview_"))
        .count();
    assert!(previews > 0, "no previews");

    // Without a body model the position measures stop, naming the setting;
    // nothing else reruns.
    let toml = fs::read_to_string(data.join("corpus.toml")).unwrap();
    let without: String = toml
        .lines()
        .filter(|l| !l.starts_with("body_model"))
        .map(|l| format!("{l}\n"))
        .collect();
    fs::write(data.join("corpus.toml"), without).unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let f = failures(&build);
    let mut stages: Vec<&str> = f.iter().map(|x| x.0.as_str()).collect();
    stages.sort();
    assert_eq!(stages, ["evaluate", "fgd_model"], "{f:?}");
    assert!(
        f.iter().all(|x| x.2.contains("set [motion] body_model")),
        "{f:?}"
    );
    fs::write(data.join("corpus.toml"), toml).unwrap();
    let o = run(&[]);
    assert!(o.status.success(), "{}", stderr(&o));

    // A corrupt npz: a failures row naming it; the rest stays complete.
    let cut = fs::read(data.join(format!("smplxflame_30/{}.npz", pieces[0].0))).unwrap();
    fs::write(data.join("smplxflame_30/broken.npz"), &cut[..cut.len() / 2]).unwrap();
    fs::copy(
        data.join(format!("wave16k/{}.wav", pieces[0].0)),
        data.join("wave16k/broken.wav"),
    )
    .unwrap();
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let f = failures(&build);
    assert_eq!(f.len(), 1, "{f:?}");
    assert_eq!(f[0].0, "ingest");
    assert_eq!(f[0].1, "smplxflame_30/broken.npz");
    assert!(f[0].2.contains("not a readable .npz"), "{f:?}");
    for (name, _) in &pieces {
        assert!(build.join(format!("render/bvh/{name}.npz")).is_file());
    }
    fs::remove_file(data.join("smplxflame_30/broken.npz")).unwrap();
    fs::remove_file(data.join("wave16k/broken.wav")).unwrap();

    // gesture synthesize on the SMPL-X build: npz of the audio's length.
    let (name, seconds) = &pieces[3];
    let out = dir.path().join("synth.npz");
    let o = gesture(&[
        "synthesize".as_ref(),
        data.join(format!("wave16k/{name}.wav")).as_os_str(),
        "--transcript".as_ref(),
        data.join(format!("textgrid/{name}.TextGrid")).as_os_str(),
        "--build".as_ref(),
        build.as_os_str(),
        "-o".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = read_motion(&out);
    assert!(
        (m.frames as f64 - seconds * 30.0).abs() <= 1.0,
        "{}",
        m.frames
    );
    let rendered = read_motion(&build.join(format!("render/bvh/{name}.npz")));
    assert_eq!(m.npz.arrays.len(), rendered.npz.arrays.len());
    let o = gesture(&[
        "synthesize".as_ref(),
        data.join(format!("wave16k/{name}.wav")).as_os_str(),
        "--build".as_ref(),
        build.as_os_str(),
        "-o".as_ref(),
        dir.path().join("synth.bvh").as_os_str(),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("name the output .npz"),
        "{}",
        stderr(&o)
    );
}

/// Largest |difference| between the chosen joints' axis-angles of `a` at
/// frame `fa(k)` and `b` at frame k, over b's frames.
fn worst(a: &SmplMotion, b: &SmplMotion, joints: &[usize], fa: impl Fn(usize) -> usize) -> f64 {
    let w = a.body.joints().len() * 3;
    let mut worst: f64 = 0.0;
    for k in 0..b.frames {
        for &j in joints {
            for x in 0..3 {
                let d = a.poses[fa(k) * w + j * 3 + x] - b.poses[k * w + j * 3 + x];
                worst = worst.max(d.abs());
            }
        }
    }
    worst
}

#[test]
fn the_motion_table_renders_back_to_the_source_axis_angles() {
    let t = "the_motion_table_renders_back_to_the_source_axis_angles";
    let Some(fx) = support::fixtures_with(t, &["beat2-take"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let take = fx.join("beat2-take/2_scott_0_1_1.npz");
    let source = read_motion(&take);
    let joints = select_joints(source.body, &UPPER_BODY.map(String::from)).unwrap();
    for (fps, step) in [("30", 1), ("20", 3)] {
        let table = dir.path().join(format!("t{fps}.parquet"));
        let back = dir.path().join(format!("back{fps}.npz"));
        let o = gesture(&[
            "bvh2features".as_ref(),
            take.as_os_str(),
            "-o".as_ref(),
            table.as_os_str(),
            "--fps".as_ref(),
            fps.as_ref(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let o = gesture(&[
            "features2bvh".as_ref(),
            table.as_os_str(),
            "--skeleton".as_ref(),
            take.as_os_str(),
            "-o".as_ref(),
            back.as_os_str(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let b = read_motion(&back);
        assert_eq!(b.fps, 30.0);
        if step == 1 {
            // On the source's own grid every frame comes back.
            assert_eq!(b.frames, source.frames);
            let d = worst(&source, &b, &joints, |k| k);
            println!("30 fps grid: worst axis-angle difference {d:.3e} rad");
            assert!(d < 1e-5, "{d}");
        } else {
            // On the 20 fps grid, the source frames that lie on it (every third).
            let on_grid: Vec<usize> = (0..b.frames).step_by(step).collect();
            let mut sub = b.clone();
            let w = b.body.joints().len() * 3;
            sub.poses = on_grid
                .iter()
                .flat_map(|&k| b.poses[k * w..(k + 1) * w].to_vec())
                .collect();
            sub.frames = on_grid.len();
            let d = worst(&source, &sub, &joints, |k| k * step);
            println!("20 fps grid: worst axis-angle difference on its frames {d:.3e} rad");
            assert!(d < 1e-5, "{d}");
        }
        // The joints the table does not hold are the first frame's.
        let w = b.body.joints().len() * 3;
        let pelvis = &b.poses[w * (b.frames - 1)..][..3];
        for (x, v) in pelvis.iter().enumerate() {
            assert!((v - source.poses[x]).abs() < 1e-6);
        }
    }
    // gesture preview draws an npz through its body model, and says what it needs without one.
    let model = dir.path().join("body.npz");
    fs::write(&model, npz::write(&body_model()).unwrap()).unwrap();
    let sheet = dir.path().join("take.png");
    let o = gesture(&[
        "preview".as_ref(),
        take.as_os_str(),
        "--body-model".as_ref(),
        model.as_os_str(),
        "--end".as_ref(),
        "2".as_ref(),
        "-o".as_ref(),
        sheet.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(fs::metadata(&sheet).unwrap().len() > 1000);
    let o = gesture(&[
        "preview".as_ref(),
        take.as_os_str(),
        "-o".as_ref(),
        sheet.as_os_str(),
    ]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("pass --body-model"), "{}", stderr(&o));
}
