//! Shared by the SMPL tests: a small synthetic SMPL-X body model of the
//! smplx npz form (the real one is licence-gated), and a BEAT2-layout
//! corpus cut from the shared real take.

#![allow(dead_code)]

use std::fs;
use std::path::Path;

use gesture_formats::npz::{self, NpyArray, NpyData, Npz};
use gesture_formats::smpl::Body;
use gesture_formats::textgrid::{self, TextGrid};

/// An SMPL-X body model of the smplx npz form: one vertex per joint (the
/// regressor the identity), rest joints 8 cm from their parents, 10 shape
/// directions that stretch the template.
pub fn body_model() -> Npz {
    let parents = Body::SmplX.parents();
    let j = parents.len();
    let mut rest: Vec<[f64; 3]> = Vec::new();
    for (i, p) in parents.iter().enumerate() {
        let a = i as f64 * 0.7;
        let base = p.map_or([0.0, 0.95, 0.0], |p| rest[p]);
        rest.push([
            base[0] + 0.08 * a.cos(),
            base[1] + 0.05,
            base[2] + 0.08 * a.sin(),
        ]);
    }
    let f64s = |shape: &[usize], v: Vec<f64>| NpyArray {
        shape: shape.to_vec(),
        data: NpyData::F64(v),
    };
    let mut n = Npz::default();
    n.set(
        "v_template",
        f64s(&[j, 3], rest.iter().flatten().copied().collect()),
    );
    let dirs = (0..j * 3 * 10)
        .map(|i| 0.001 * ((i % 7) as f64 - 3.0))
        .collect();
    n.set("shapedirs", f64s(&[j, 3, 10], dirs));
    let mut reg = vec![0.0; j * j];
    (0..j).for_each(|i| reg[i * j + i] = 1.0);
    n.set("J_regressor", f64s(&[j, j], reg));
    let tree: Vec<i64> = parents
        .iter()
        .map(|p| p.map_or(4294967295, |p| p as i64))
        .chain(0..j as i64)
        .collect();
    n.set(
        "kintree_table",
        NpyArray {
            shape: vec![2, j],
            data: NpyData::I64(tree),
        },
    );
    n
}

/// The BEAT2 take's name in the `beat2-take` fixture.
pub const TAKE: &str = "2_scott_0_1_1";

/// Rows `rows` of every per-frame key (2-D or more, `frames` rows) of
/// `n`, in its own dtype; the other keys as they are.
fn cut_rows(n: &Npz, frames: usize, rows: std::ops::Range<usize>) -> Npz {
    let mut out = n.clone();
    for (_, a) in out.arrays.iter_mut() {
        if a.shape.len() < 2 || a.shape[0] != frames {
            continue;
        }
        let w: usize = a.shape[1..].iter().product();
        let r = rows.start * w..rows.end * w;
        a.data = match &a.data {
            NpyData::F32(v) => NpyData::F32(v[r].to_vec()),
            NpyData::F64(v) => NpyData::F64(v[r].to_vec()),
            other => panic!("a per-frame key of {other:?}"),
        };
        a.shape[0] = rows.len();
    }
    out
}

/// The words tier's silences: the middle of each empty interval, s.
fn pauses(tg: &TextGrid) -> Vec<f64> {
    tg.tier("words")
        .expect("a words tier")
        .items
        .iter()
        .filter(|i| i.text.trim().is_empty() && i.xmax - i.xmin > 0.15)
        .map(|i| (i.xmin + i.xmax) / 2.0)
        .collect()
}

/// `tg` between `t0` and `t1` s, shifted to start at 0.
fn cut_textgrid(tg: &TextGrid, t0: f64, t1: f64) -> TextGrid {
    let mut out = tg.clone();
    out.xmin = 0.0;
    out.xmax = t1 - t0;
    for tier in out.tiers.iter_mut() {
        tier.xmin = 0.0;
        tier.xmax = t1 - t0;
        tier.items = tier
            .items
            .iter()
            .filter(|i| i.xmax > t0 + 1e-9 && i.xmin < t1 - 1e-9)
            .map(|i| textgrid::Interval {
                xmin: i.xmin.max(t0) - t0,
                xmax: i.xmax.min(t1) - t0,
                text: i.text.clone(),
            })
            .collect();
    }
    out
}

/// A BEAT2-layout corpus in `out` of `pieces` recordings cut from the
/// shared take at the words tier's pauses nearest equal parts:
/// `wave16k/NAME.wav` (the take's float WAV), `smplxflame_30/NAME.npz`
/// (its frames, every key in its dtype), `textgrid/NAME.TextGrid`, and
/// `train_test_split.csv` listing them with `types` in turn. Returns the
/// names and each piece's duration, s.
pub fn beat2_corpus(take: &Path, out: &Path, pieces: usize, types: &[&str]) -> Vec<(String, f64)> {
    for d in ["wave16k", "smplxflame_30", "textgrid"] {
        fs::create_dir_all(out.join(d)).unwrap();
    }
    let mut wav = hound::WavReader::open(take.join(format!("{TAKE}.wav"))).unwrap();
    let spec = wav.spec();
    let samples: Vec<f32> = wav.samples::<f32>().map(Result::unwrap).collect();
    let rate = f64::from(spec.sample_rate);
    let npz_bytes = fs::read(take.join(format!("{TAKE}.npz"))).unwrap();
    let motion = npz::read(&npz_bytes).unwrap();
    let frames = motion.get("poses").unwrap().shape[0];
    let tg_bytes = fs::read(take.join(format!("{TAKE}.TextGrid"))).unwrap();
    let tg = textgrid::parse(&tg_bytes).unwrap();
    // Cut where the motion still runs (it ends before the audio).
    let end = (frames as f64 / 30.0).min(samples.len() as f64 / rate);
    let gaps = pauses(&tg);
    let mut cuts = vec![0.0];
    for k in 1..pieces {
        let want = end * k as f64 / pieces as f64;
        let nearest = gaps
            .iter()
            .copied()
            .min_by(|a, b| (a - want).abs().total_cmp(&(b - want).abs()))
            .unwrap();
        cuts.push((nearest * 30.0).round() / 30.0);
    }
    cuts.push((end * 30.0).floor() / 30.0);
    let mut csv = String::from("id,type\n");
    let mut made = Vec::new();
    for k in 0..pieces {
        let (t0, t1) = (cuts[k], cuts[k + 1]);
        let name = format!("{TAKE}_p{}", k + 1);
        let (s0, s1) = ((t0 * rate).round() as usize, (t1 * rate).round() as usize);
        let mut w =
            hound::WavWriter::create(out.join(format!("wave16k/{name}.wav")), spec).unwrap();
        for &x in &samples[s0..s1] {
            w.write_sample(x).unwrap();
        }
        w.finalize().unwrap();
        let (f0, f1) = ((t0 * 30.0).round() as usize, (t1 * 30.0).round() as usize);
        let piece = cut_rows(&motion, frames, f0..f1.min(frames));
        fs::write(
            out.join(format!("smplxflame_30/{name}.npz")),
            npz::write(&piece).unwrap(),
        )
        .unwrap();
        fs::write(
            out.join(format!("textgrid/{name}.TextGrid")),
            textgrid::write_long(&cut_textgrid(&tg, t0, t1)),
        )
        .unwrap();
        csv += &format!("{name},{}\n", types[k % types.len()]);
        made.push((name, (s1 - s0) as f64 / rate));
    }
    fs::write(out.join("train_test_split.csv"), csv).unwrap();
    made
}
