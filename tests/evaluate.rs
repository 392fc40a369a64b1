//! `gesture evaluate`: the GENEA 2020 measures on folders of BVH files, and
//! their sanity properties (natural vs itself, a still pose, mismatched motion).

use std::fs;
use std::path::Path;
use std::process::{Command, Output};

use arrow_array::Array;
use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

fn run(args: &[&str]) -> Output {
    Command::new(BIN)
        .arg("evaluate")
        .args(args)
        .output()
        .unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// `bvh`'s hierarchy and frame time with `frames` as its motion lines.
fn with_frames(bvh: &str, frames: &[&str]) -> String {
    let (head, motion) = bvh.split_once("MOTION").unwrap();
    let time = motion
        .lines()
        .find(|l| l.starts_with("Frame Time:"))
        .unwrap();
    format!(
        "{head}MOTION\nFrames: {}\n{time}\n{}\n",
        frames.len(),
        frames.join("\n")
    )
}

/// The motion lines of `bvh`.
fn frame_lines(bvh: &str) -> Vec<&str> {
    let motion = bvh.split_once("MOTION").unwrap().1;
    motion
        .lines()
        .skip_while(|l| !l.starts_with("Frame Time:"))
        .skip(1)
        .filter(|l| !l.trim().is_empty())
        .collect()
}

/// `bvh` with its first pose held still.
fn still(bvh: &str) -> String {
    let lines = frame_lines(bvh);
    with_frames(bvh, &vec![lines[0]; lines.len()])
}

/// Write natural, copy, pose (held still) and mismatched (each sequence gets
/// `mismatch(i)`'s motion) folders for `texts`; score them; the metrics.
fn score(
    dir: &Path,
    texts: &[String],
    mismatch: impl Fn(usize) -> String,
) -> (
    std::collections::BTreeMap<(String, String, String), f64>,
    String,
) {
    let folders = ["natural", "copy", "pose", "mismatched"].map(|n| {
        let p = dir.join(n);
        fs::create_dir_all(&p).unwrap();
        p
    });
    for (i, t) in texts.iter().enumerate() {
        let name = format!("seq{i}.bvh");
        fs::write(folders[0].join(&name), t).unwrap();
        fs::write(folders[1].join(&name), t).unwrap();
        fs::write(folders[2].join(&name), still(t)).unwrap();
        fs::write(folders[3].join(&name), mismatch(i)).unwrap();
    }
    let out = dir.join("report");
    let sys: Vec<String> = ["copy", "pose", "mismatched"]
        .iter()
        .zip(&folders[1..])
        .map(|(n, p)| format!("{n}={}", p.display()))
        .collect();
    let mut args = vec![
        "--reference",
        folders[0].to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ];
    for s in &sys {
        args.extend(["--system", s.as_str()]);
    }
    let o = run(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    (
        metrics(&out),
        fs::read_to_string(out.join("report.md")).unwrap(),
    )
}

/// The sanity checks of the GENEA measures on scored folders.
fn assert_sane(m: &std::collections::BTreeMap<(String, String, String), f64>, report: &str) {
    let get = |s: &str, k: &str| m[&(s.to_string(), "*".to_string(), k.to_string())];
    assert_eq!(get("copy", "hellinger_speed"), 0.0);
    // 1 to within the scripts' own iteration: scikit-learn's power iteration
    // stops at its tolerance a little short of the exact value 1.
    assert!(
        (get("copy", "cca") - 1.0).abs() < 1e-5,
        "{}",
        get("copy", "cca")
    );
    assert_eq!(get("copy", "aj"), get("natural", "aj"));
    assert!(get("natural", "aj") > 0.0 && get("natural", "aa") > 0.0);
    assert_eq!(get("pose", "aj"), 0.0);
    assert_eq!(get("pose", "aa"), 0.0);
    assert!(
        get("mismatched", "cca") < get("copy", "cca") - 0.01,
        "{m:?}"
    );
    // A still pose has no CCA (constant): said, not NaN.
    assert!(
        report.contains("CCA undefined") && !report.contains("NaN"),
        "{report}"
    );
}

/// Rows of metrics.parquet as (system, sequence, metric) -> value (a
/// `gesture evaluate` report: no split).
fn metrics(dir: &Path) -> std::collections::BTreeMap<(String, String, String), f64> {
    split_metrics(&dir.join("metrics.parquet"))
        .into_iter()
        .map(|((_, system, sequence, metric), v)| ((system, sequence, metric), v))
        .collect()
}

/// The demo corpus's procedural motion (`gesture demo-motion`), four recordings.
fn demo_motion(dir: &Path) -> Vec<String> {
    let demo = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo");
    let corpus = dir.join("demo");
    fs::create_dir_all(&corpus).unwrap();
    for sub in ["Audio", "Transcripts", "Alignments"] {
        std::os::unix::fs::symlink(demo.join(sub), corpus.join(sub)).unwrap();
    }
    let o = Command::new(BIN)
        .arg("demo-motion")
        .arg(&corpus)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    (1..=4)
        .map(|i| fs::read_to_string(corpus.join(format!("Motion/Recording_{i:03}.bvh"))).unwrap())
        .collect()
}

#[test]
fn natural_scores_itself_perfectly_a_still_pose_has_no_jerk_and_mismatched_motion_correlates_less()
{
    let dir = tempfile::tempdir().unwrap();
    // The mismatched control plays the next recording's motion (the challenge's M).
    let texts = demo_motion(dir.path());
    let (m, report) = score(dir.path(), &texts, |i| texts[(i + 1) % texts.len()].clone());
    eprintln!("{report}");
    assert_sane(&m, &report);
    assert!(
        report.contains("| copy | 4 |") && report.contains("| pose | 4 |"),
        "{report}"
    );
}

#[test]
fn the_measures_are_sane_on_real_mocap() {
    let t = "the_measures_are_sane_on_real_mocap";
    let Some(path) = support::fixture(t, "zeggs-067/067_Speech_2_x_1_0.bvh") else {
        return;
    };
    let text = fs::read_to_string(path).unwrap();
    let lines = frame_lines(&text);
    let half = lines.len() / 2;
    // The two halves as two sequences; mismatched swaps them.
    let texts = [
        with_frames(&text, &lines[..half]),
        with_frames(&text, &lines[half..]),
    ];
    let dir = tempfile::tempdir().unwrap();
    let (m, report) = score(dir.path(), &texts, |i| texts[1 - i].clone());
    eprintln!("{report}");
    assert_sane(&m, &report);
}

#[test]
fn bad_arguments_and_files_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let (natural, broken) = (dir.path().join("natural"), dir.path().join("broken"));
    fs::create_dir_all(&natural).unwrap();
    fs::create_dir_all(&broken).unwrap();
    let t = support::bvh_text(600, 60.0);
    fs::write(natural.join("a.bvh"), &t).unwrap();
    fs::write(natural.join("b.bvh"), &t).unwrap();
    fs::write(broken.join("a.bvh"), &t[..t.len() / 2]).unwrap();
    let out = dir.path().join("report");
    let o = run(&[
        "--reference",
        natural.to_str().unwrap(),
        "--system",
        &format!("broken={}", broken.display()),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let report = fs::read_to_string(out.join("report.md")).unwrap();
    // The cut-off file names its line; the missing one its name; the rest is scored.
    assert!(
        report.contains("a.bvh") && report.contains("line "),
        "{report}"
    );
    assert!(report.contains("no b.bvh"), "{report}");
    assert!(report.contains("| natural | 2 |"), "{report}");
    // A joint the reference skeleton lacks: an error listing its joints.
    let o = run(&[
        "--reference",
        natural.to_str().unwrap(),
        "--joints",
        "Hips,Tail",
        "-o",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("joint 'Tail' is not in the skeleton; its joints are: Hips, Spine"),
        "{e}"
    );
    let o = run(&[
        "--reference",
        natural.to_str().unwrap(),
        "--system",
        "x",
        "-o",
        "r",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("NAME=DIR"), "{}", stderr(&o));
}

/// `bvh` with every motion value moved by a smooth, deterministic offset (degrees / cm).
fn perturbed(bvh: &str) -> String {
    let lines = frame_lines(bvh);
    let moved: Vec<String> = lines
        .iter()
        .enumerate()
        .map(|(i, l)| {
            l.split_whitespace()
                .enumerate()
                .map(|(k, v)| {
                    let x: f64 = v.parse().unwrap();
                    format!("{:.4}", x + 10.0 * (0.07 * i as f64 + 1.7 * k as f64).sin())
                })
                .collect::<Vec<_>>()
                .join(" ")
        })
        .collect();
    with_frames(bvh, &moved.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn the_measures_match_the_2020_scripts_in_numpy_and_scikit_learn() {
    let t = "the_measures_match_the_2020_scripts_in_numpy_and_scikit_learn";
    let Some(py) = support::python_with(t, &["numpy", "scipy", "sklearn", "pyarrow", "bvh"]) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (natural, system) = (dir.path().join("natural"), dir.path().join("perturbed"));
    // Real mocap (the ZEGGS take in three parts, against itself perturbed),
    // when the fixtures are here; the demo pair below needs none.
    let mocap = support::fixture(t, "zeggs-067/067_Speech_2_x_1_0.bvh");
    if let Some(path) = &mocap {
        let text = fs::read_to_string(path).unwrap();
        let lines = frame_lines(&text);
        let third = lines.len() / 3;
        fs::create_dir_all(&natural).unwrap();
        fs::create_dir_all(&system).unwrap();
        for (i, part) in [
            &lines[..third],
            &lines[third..2 * third],
            &lines[2 * third..],
        ]
        .iter()
        .enumerate()
        {
            let seq = with_frames(&text, part);
            fs::write(natural.join(format!("part{i}.bvh")), &seq).unwrap();
            fs::write(system.join(format!("part{i}.bvh")), perturbed(&seq)).unwrap();
        }
    }
    // The demo's procedural motion, three recordings, against the next
    // recording's (the mismatched control; the fourth joins, so the pooled
    // histograms differ): its positions are nearly collinear (kept singular
    // values down to 4e-8 of the largest), where CCA depends on
    // scikit-learn's own pseudo-inverse cut-off and on the order of its
    // products.
    let (demo_natural, demo_mismatched) = (dir.path().join("demo_n"), dir.path().join("demo_m"));
    fs::create_dir_all(&demo_natural).unwrap();
    fs::create_dir_all(&demo_mismatched).unwrap();
    let texts = demo_motion(dir.path());
    for i in 0..3 {
        fs::write(demo_natural.join(format!("r{i}.bvh")), &texts[i]).unwrap();
        fs::write(demo_mismatched.join(format!("r{i}.bvh")), &texts[i + 1]).unwrap();
    }
    // The default histogram and the 2020 script's own (--compat genea2020),
    // then the demo pair.
    // Tolerances (relative), from positions the script computes itself:
    // the README's figures for the ZEGGS take asserted at 1e-12; the demo
    // pair's nearly collinear positions, where CCA turns the positions'
    // 1e-14 differences into 2e-9 (the README), at 1e-8.
    let mut cases = vec![(&demo_natural, &demo_mismatched, [].as_slice(), "1e-8")];
    if mocap.is_some() {
        cases.push((&natural, &system, [].as_slice(), "1e-12"));
        cases.push((&natural, &system, &["--compat", "genea2020"], "1e-12"));
    }
    for (k, (natural, system, extra, tolerance)) in cases.iter().enumerate() {
        let out = dir.path().join(format!("report{k}"));
        let system = format!("perturbed={}", system.display());
        let mut args = vec![
            "--reference",
            natural.to_str().unwrap(),
            "--system",
            &system,
            "--save-positions",
            "-o",
            out.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        // RightHand and LeftHand in the GENEA 2020 joint order; the script
        // reads the BVH folders itself (its own forward kinematics and
        // resampling) and the report's metrics.
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/genea_metrics.py");
        let o = Command::new(&py)
            .arg(script)
            .arg(&out)
            .args(["20", "10,13", tolerance])
            .arg(format!("natural={}", natural.display()))
            .arg(&system)
            .output()
            .unwrap();
        let said = String::from_utf8_lossy(&o.stdout);
        eprintln!("{said}{}", stderr(&o));
        assert!(o.status.success(), "{said}{}", stderr(&o));
    }
}

#[test]
fn the_frechet_distance_matches_scipys_sqrtm_formula() {
    let t = "the_frechet_distance_matches_scipys_sqrtm_formula";
    let Some(py) = support::python_with(t, &["numpy", "scipy"]) else {
        return;
    };
    use gesture_eval::eval::frechet::frechet_distance;
    use gesture_pipeline::commands::evaluate::npy;
    let dir = tempfile::tempdir().unwrap();
    let mut rng = gesture_core::rng::Rng::new(11);
    // 32-D features (the FGD's width): a correlated set, and one shifted and rescaled.
    let (rows, dim) = (300, 32);
    let mix: Vec<f64> = (0..dim * dim).map(|_| 0.3 * rng.normal()).collect();
    let mut set = |shift: f64, scale: f64| -> Vec<f64> {
        (0..rows)
            .flat_map(|_| {
                let z: Vec<f64> = (0..dim).map(|_| rng.normal()).collect();
                (0..dim)
                    .map(|i| {
                        let v: f64 = (0..dim).map(|k| mix[i * dim + k] * z[k]).sum();
                        shift + scale * (v + 0.2 * z[i])
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let cases = [
        (set(0.0, 1.0), set(0.0, 1.0)),
        (set(0.0, 1.0), set(0.3, 1.5)),
    ];
    for (k, (a, b)) in cases.iter().enumerate() {
        let (pa, pb) = (
            dir.path().join(format!("a{k}.npy")),
            dir.path().join(format!("b{k}.npy")),
        );
        fs::write(&pa, npy(&[rows, dim], a)).unwrap();
        fs::write(&pb, npy(&[rows, dim], b)).unwrap();
        let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/frechet.py");
        let o = Command::new(&py)
            .arg(script)
            .arg(&pa)
            .arg(&pb)
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", stderr(&o));
        let theirs: f64 = String::from_utf8_lossy(&o.stdout).trim().parse().unwrap();
        let ours = frechet_distance(a, b, dim).unwrap();
        let rel = (ours - theirs).abs() / theirs.abs();
        eprintln!("Frechet distance: ours {ours}, scipy {theirs}, relative {rel:.1e}");
        assert!(rel < 1e-6, "ours {ours}, scipy {theirs}");
    }
}

/// Rows of a pipeline metrics.parquet as (split, system, sequence, metric) -> value.
fn split_metrics(file: &Path) -> std::collections::BTreeMap<(String, String, String, String), f64> {
    let b = gesture_pipeline::engine::parquet_io::read(file).unwrap();
    let s = |name: &str| {
        b.column_by_name(name)
            .unwrap()
            .as_any()
            .downcast_ref::<arrow_array::StringArray>()
            .unwrap()
            .clone()
    };
    let (split, system, sequence, metric) = (s("split"), s("system"), s("sequence"), s("metric"));
    let value = b
        .column_by_name("value")
        .unwrap()
        .as_any()
        .downcast_ref::<arrow_array::Float64Array>()
        .unwrap()
        .clone();
    let text = |a: &arrow_array::StringArray, i: usize| {
        if a.is_null(i) {
            "*".to_string()
        } else {
            a.value(i).to_string()
        }
    };
    (0..b.num_rows())
        .map(|i| {
            let key = (
                text(&split, i),
                text(&system, i),
                text(&sequence, i),
                text(&metric, i),
            );
            (key, value.value(i))
        })
        .collect()
}

#[test]
fn the_pipeline_scores_the_demo_controls_and_the_fgd_ranks_them() {
    let dir = tempfile::tempdir().unwrap();
    demo_motion(dir.path());
    let corpus = dir.path().join("demo");
    fs::copy(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo/corpus.toml"),
        corpus.join("corpus.toml"),
    )
    .unwrap();
    let build = dir.path().join("build");
    let o = Command::new(BIN)
        .args(["run", "--until", "evaluate", "--data"])
        .arg(&corpus)
        .arg("--build")
        .arg(&build)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.contains("[fgd_model] FGD encoder trained on 178 windows"),
        "{err}"
    );
    let out = build.join("evaluate/evaluation");
    let m = split_metrics(&out.join("metrics.parquet"));
    let get = |split: &str, system: &str, metric: &str| {
        let k = (split.into(), system.into(), "*".into(), metric.into());
        *m.get(&k).unwrap_or_else(|| panic!("no {k:?} in {m:?}"))
    };
    for split in ["dev", "test"] {
        let fgd = |s: &str| get(split, s, "fgd");
        eprintln!(
            "{split}: FGD natural {}, dae {}, mismatched {}, mean pose {}",
            fgd("natural"),
            fgd("dae_reconstruction"),
            fgd("mismatched"),
            fgd("mean_pose")
        );
        // 0 up to the eigendecomposition's round-off.
        assert!(fgd("natural") < 1e-6);
        assert!(fgd("natural") < fgd("dae_reconstruction"));
        assert!(fgd("dae_reconstruction") < fgd("mismatched"));
        assert!(fgd("natural") < fgd("mean_pose"));
        assert_eq!(get(split, "natural", "hellinger_speed"), 0.0);
        assert!((get(split, "natural", "cca") - 1.0).abs() < 1e-5);
        assert!(get(split, "mismatched", "cca") < get(split, "natural", "cca") - 0.01);
        assert_eq!(get(split, "mean_pose", "aj"), 0.0);
        assert_eq!(get(split, "mean_pose", "aa"), 0.0);
        // The Leaderboard's measures, per split, on the sentences' exp maps.
        assert_eq!(get(split, "natural", "fd_g"), 0.0);
        // A held pose: 0 up to the rounding of its mean.
        assert!(get(split, "mean_pose", "var_k") < 1e-20);
        assert!(get(split, "mean_pose", "l1_div") < 1e-9);
        assert!(get(split, "natural", "fd_g") < get(split, "mismatched", "fd_g"));
        assert!(get(split, "mismatched", "fd_g") < get(split, "mean_pose", "fd_g"));
        assert!(get(split, "natural", "var_k") > 0.0 && get(split, "natural", "l1_div") > 0.0);
        // Plausibility: a held pose is frozen, natural motion is not, and
        // about 1% of natural frames pass its own 99th percentile of jerk.
        assert!(get(split, "mean_pose", "plaus_frozen") > 0.5);
        assert_eq!(get(split, "mean_pose", "plaus_still_wrists"), 1.0);
        let still = get(split, "natural", "plaus_still_wrists");
        assert!(
            still > 0.0 && still < 1.0,
            "natural motion's still wrists {still}"
        );
        assert_eq!(get(split, "natural", "plaus_frozen"), 0.0);
        let jitter = get(split, "natural", "plaus_jitter");
        assert!(
            (0.005..0.015).contains(&jitter),
            "{split}: natural jitter {jitter}"
        );
        // The results card: natural motion's distances to itself have
        // intervals holding 0; the mean pose's FGD interval lies above 0,
        // its value above mismatched motion's.
        let card: serde_json::Value =
            serde_json::from_slice(&fs::read(out.join("results.json")).unwrap()).unwrap();
        let number = |system: &str, metric: &str| {
            card["numbers"]
                .as_array()
                .unwrap()
                .iter()
                .find(|n| n["split"] == split && n["system"] == system && n["metric"] == metric)
                .cloned()
                .unwrap_or_else(|| panic!("{split} {system} {metric} not on the card"))
        };
        for metric in ["fgd", "fd_g", "fd_k", "hellinger_speed"] {
            let n = number("natural", metric);
            let (lo, hi) = (n["low"].as_f64().unwrap(), n["high"].as_f64().unwrap());
            assert!(
                lo <= 0.0 && hi >= 0.0,
                "{split} natural {metric}: [{lo}, {hi}]"
            );
        }
        let (still, other) = (number("mean_pose", "fgd"), number("mismatched", "fgd"));
        assert!(still["low"].as_f64().unwrap() > 0.0, "{split}: {still}");
        assert!(still["value"].as_f64().unwrap() > other["value"].as_f64().unwrap());
        assert_eq!(card["splits"].as_array().unwrap().len(), 2);
        for plot in ["speed_histograms", "joint_jerk", "fgd"] {
            let png = fs::read(out.join(format!("{plot}_{split}.png"))).unwrap();
            assert!(
                png.starts_with(b"\x89PNG\r\n\x1a\n") && png.len() > 10_000,
                "{plot}"
            );
        }
    }
    let report = fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Results card (`results.json`)"), "{report}");
    assert!(report.contains("### test: Intervals"), "{report}");
    assert!(
        report.contains("not comparable")
            && report.contains("![FGD per system (dev)](fgd_dev.png)"),
        "{report}"
    );
    // The build's encoder scores BVH folders too: a copy is at distance 0.
    let motion = corpus.join("Motion");
    let scored = dir.path().join("cli");
    let encoder = build.join("fgd_model/fgd");
    let o = run(&[
        "--reference",
        motion.to_str().unwrap(),
        "--system",
        &format!("copy={}", motion.display()),
        "--fgd-encoder",
        encoder.to_str().unwrap(),
        "-o",
        scored.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let m = metrics(&scored);
    assert!(m[&("copy".into(), "*".into(), "fgd".into())] < 1e-6);
    assert!(scored.join("fgd.png").is_file());
    // An encoder of another frame rate is refused, naming the sequence.
    let o = run(&[
        "--reference",
        motion.to_str().unwrap(),
        "--fps",
        "30",
        "--fgd-encoder",
        encoder.to_str().unwrap(),
        "-o",
        scored.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("the FGD encoder was trained on"),
        "{}",
        stderr(&o)
    );
}

mod smpl_support;

/// Rows of a `gesture evaluate` metrics.parquet over every sequence: (system, metric) -> value.
fn overall_metrics(file: &Path) -> std::collections::BTreeMap<(String, String), f64> {
    split_metrics(file)
        .into_iter()
        .filter(|((_, _, sequence, _), _)| sequence == "*")
        .map(|((_, system, _, metric), v)| ((system, metric), v))
        .collect()
}

#[test]
fn leaderboard_measures_match_numpy_on_real_beat2_motion() {
    let t = "leaderboard_measures_match_numpy_on_real_beat2_motion";
    let Some(fx) = support::fixtures_with(t, &["beat2-take"]) else {
        return;
    };
    let Some(py) = support::python_with(t, &["numpy", "scipy"]) else {
        return;
    };
    use gesture_formats::npz::{self, NpyData};
    let dir = tempfile::tempdir().unwrap();
    let natural = dir.path().join("natural");
    let pieces = smpl_support::beat2_corpus(&fx.join("beat2-take"), &natural, 4, &["train"]);
    let natural = natural.join("smplxflame_30");
    // Two systems made from the real motion: a wobble added to every
    // axis-angle, and every second frame dropped (the same motion twice as
    // fast). (Permuting frames or pieces would pool the same frames, where
    // FD_g is round-off on both sides.)
    let (reversed, mismatched) = (dir.path().join("wobbly"), dir.path().join("fast"));
    for d in [&reversed, &mismatched] {
        fs::create_dir_all(d).unwrap();
    }
    for (name, _) in &pieces {
        let bytes = fs::read(natural.join(format!("{name}.npz"))).unwrap();
        let n = npz::read(&bytes).unwrap();
        let frames = n.get("poses").unwrap().shape[0];
        let edit = |keep: &dyn Fn(usize) -> bool, wobble: f64| {
            let mut out = n.clone();
            let rows: Vec<usize> = (0..frames).filter(|&f| keep(f)).collect();
            for key in ["poses", "trans", "expressions"] {
                let a = n.get(key).unwrap().clone();
                let w = a.shape[1];
                let pick = |v: &[f64]| -> Vec<f64> {
                    rows.iter()
                        .flat_map(|&f| (0..w).map(move |d| (f, d)))
                        .map(|(f, d)| {
                            let x = v[f * w + d];
                            if key == "poses" {
                                x + wobble * (0.3 * f as f64 + 0.7 * d as f64).sin()
                            } else {
                                x
                            }
                        })
                        .collect()
                };
                let data = match &a.data {
                    NpyData::F32(v) => {
                        let v: Vec<f64> = v.iter().map(|&x| f64::from(x)).collect();
                        NpyData::F32(pick(&v).iter().map(|&x| x as f32).collect())
                    }
                    NpyData::F64(v) => NpyData::F64(pick(v)),
                    other => panic!("{other:?}"),
                };
                out.set(
                    key,
                    npz::NpyArray {
                        shape: vec![rows.len(), w],
                        data,
                    },
                );
            }
            npz::write(&out).unwrap()
        };
        fs::write(reversed.join(format!("{name}.npz")), edit(&|_| true, 0.05)).unwrap();
        fs::write(
            mismatched.join(format!("{name}.npz")),
            edit(&|f| f % 2 == 0, 0.0),
        )
        .unwrap();
    }
    let model = dir.path().join("body.npz");
    fs::write(&model, npz::write(&smpl_support::body_model()).unwrap()).unwrap();
    let out = dir.path().join("eval");
    let system = |n: &str, d: &Path| format!("{n}={}", d.display());
    let o = Command::new(BIN)
        .arg("evaluate")
        .arg("--reference")
        .arg(&natural)
        .args(["--system", &system("wobbly", &reversed)])
        .args(["--system", &system("fast", &mismatched)])
        .arg("--body-model")
        .arg(&model)
        .args(["--save-positions", "--no-plots", "-o"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let report = fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("GENEA Leaderboard measures"), "{report}");
    let ours = overall_metrics(&out.join("metrics.parquet"));
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/leaderboard.py");
    let o = Command::new(&py)
        .arg(script)
        .arg(&natural)
        .arg(system("wobbly", &reversed))
        .arg(system("fast", &mismatched))
        .arg("--positions")
        .arg(out.join("positions"))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let theirs: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut worst: f64 = 0.0;
    for sys in ["natural", "wobbly", "fast"] {
        for m in ["fd_g", "fd_k", "var_k", "l1_div"] {
            let a = ours[&(sys.to_string(), m.to_string())];
            let b = theirs[sys][m].as_f64().unwrap();
            eprintln!("{sys} {m}: ours {a:.12e}, numpy {b:.12e}");
            if sys == "natural" && m.starts_with("fd") {
                // Natural against itself: 0 here by definition, round-off there.
                assert!(a == 0.0 && b.abs() < 1e-9, "{a} {b}");
                continue;
            }
            let rel = (a - b).abs() / b.abs();
            if m.starts_with("fd") && b < 1e-3 {
                // A distance that is a cancellation of traces of about 6 rad^2
                // (the same motion at half the frame rate): BEAT2's constant
                // dimensions make the covariances singular, and scipy's sqrtm
                // adds the square root of round-off for each null direction,
                // which ours leaves out (below n eps of the largest
                // eigenvalue); they differ by about 3e-7 here.
                eprintln!("  (a cancellation: absolute {:.1e})", (a - b).abs());
                assert!((a - b).abs() < 1e-6, "{sys} {m}: ours {a}, numpy {b}");
                continue;
            }
            worst = worst.max(rel);
            assert!(
                rel < 1e-9,
                "{sys} {m}: ours {a}, numpy {b}, relative {rel:.1e}"
            );
        }
    }
    eprintln!("worst relative difference {worst:.1e}");
    // The reference itself takes means, variances and differences in the
    // files' float32: ours (in float64) differs from that by its rounding.
    let f32s = &theirs["in_the_files_dtype"];
    let mut worst32: f64 = 0.0;
    for sys in ["wobbly", "fast"] {
        for m in ["fd_g", "fd_k", "var_k"] {
            let a = ours[&(sys.to_string(), m.to_string())];
            let b = f32s[sys][m].as_f64().unwrap();
            if m.starts_with("fd") && b < 1e-3 {
                assert!(
                    (a - b).abs() < 1e-6,
                    "{sys} {m}: ours {a}, float32 numpy {b}"
                );
                continue;
            }
            worst32 = worst32.max((a - b).abs() / b.abs());
        }
    }
    eprintln!("against the reference's float32 arithmetic: worst relative {worst32:.1e}");
    assert!(worst32 < 1e-6, "{worst32}");
    // Without a body model an npz folder still gets the rotation measures.
    let bare = dir.path().join("bare");
    let o = Command::new(BIN)
        .arg("evaluate")
        .arg("--reference")
        .arg(&natural)
        .args(["--system", &system("wobbly", &reversed), "--no-plots", "-o"])
        .arg(&bare)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = overall_metrics(&bare.join("metrics.parquet"));
    let key = |s: &str, m: &str| (s.to_string(), m.to_string());
    assert_eq!(rows[&key("wobbly", "fd_g")], ours[&key("wobbly", "fd_g")]);
    assert!(!rows.contains_key(&key("wobbly", "l1_div")));
    assert!(
        fs::read_to_string(bare.join("report.md"))
            .unwrap()
            .contains("without --body-model")
    );
}
