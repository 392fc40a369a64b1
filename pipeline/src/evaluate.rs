//! `gesture evaluate`: the GENEA 2020 objective measures on folders of BVH
//! files (natural motion and any number of systems, matched by file stem),
//! written as a `metrics` table and a `report.md`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_stages::eval::cca::genea_cca;
use gesture_stages::eval::kinematics::{
    edges, hellinger, histogram, mean_derivative_norm, speeds, wrist_share,
};
use gesture_stages::eval::positions::{Positions, positions};
use gesture_stages::eval::{MetricRow, metrics_table};

use crate::error::PipelineError;
use crate::fsutil::write_atomic;
use crate::parquet_io;
use crate::tools::{input_error, read_bvh};

/// What to score and how.
pub struct Evaluation {
    pub reference: PathBuf,
    /// (name, folder) of each system.
    pub systems: Vec<(String, PathBuf)>,
    pub out: PathBuf,
    pub fps: f64,
    pub joints: Vec<String>,
    /// Joints whose speeds make the histogram (default: both wrists).
    pub speed_joints: Vec<String>,
    /// Speed histogram range, cm/s, 1 cm/s bins (the 2020 scripts: 59).
    pub max_speed: f64,
    /// The Hellinger distance on the 2020 script's histogram (per-bin wrist share).
    pub genea2020: bool,
    /// Also write each sequence's positions as `<out>/positions/<system>/<stem>.npy`
    /// (frames x joints x 3, float64, cm): the 2020 scripts' input format.
    pub save_positions: bool,
}

/// A float64 array of `shape` (C order) in NumPy's .npy format (version 1.0).
pub fn npy(shape: &[usize], values: &[f64]) -> Vec<u8> {
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let trailing = if shape.len() == 1 { "," } else { "" };
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}{trailing}), }}",
        dims.join(", ")
    );
    // Magic (6) + version (2) + length (2) + header + newline, padded to 64 bytes.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    for v in values {
        out.extend(v.to_le_bytes());
    }
    out
}

/// The BVH files of `dir` by stem.
fn bvh_files(dir: &Path) -> Result<BTreeMap<String, PathBuf>, PipelineError> {
    let mut out = BTreeMap::new();
    for e in std::fs::read_dir(dir).map_err(PipelineError::io(dir))? {
        let p = e.map_err(PipelineError::io(dir))?.path();
        if p.extension().is_some_and(|x| x.eq_ignore_ascii_case("bvh"))
            && let Some(stem) = p.file_stem().and_then(|s| s.to_str())
        {
            out.insert(stem.to_string(), p.clone());
        }
    }
    if out.is_empty() {
        return Err(PipelineError::Other(format!(
            "{}: no .bvh files",
            dir.display()
        )));
    }
    Ok(out)
}

/// One system's positions by sequence, and the files that could not be read.
struct Loaded {
    sequences: BTreeMap<String, Positions>,
    problems: Vec<String>,
}

fn load(dir: &Path, stems: &[String], e: &Evaluation) -> Result<Loaded, PipelineError> {
    let files = bvh_files(dir)?;
    let mut out = Loaded {
        sequences: BTreeMap::new(),
        problems: Vec::new(),
    };
    for stem in stems {
        let Some(path) = files.get(stem) else {
            out.problems
                .push(format!("{}: no {stem}.bvh", dir.display()));
            continue;
        };
        let p = read_bvh(path)
            .and_then(|b| positions(&b, &e.joints, e.fps).map_err(|x| input_error(path, x)));
        match p {
            Ok(p) if p.frames() >= 4 => {
                out.sequences.insert(stem.clone(), p);
            }
            Ok(_) => out
                .problems
                .push(format!("{}: fewer than 4 frames", path.display())),
            Err(x) => out.problems.push(x.to_string()),
        }
    }
    Ok(out)
}

/// Population mean and std.
fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Each joint's speed histogram (1 cm/s bins) summed over every sequence.
fn joint_histograms(l: &Loaded, e: &Evaluation) -> Vec<Vec<f64>> {
    let edges = edges(e.max_speed, 1.0);
    let mut h = vec![vec![0.0; edges.len() - 1]; e.joints.len()];
    for p in l.sequences.values() {
        for (acc, s) in h.iter_mut().zip(speeds(p)) {
            for (b, c) in acc.iter_mut().zip(histogram(&s, &edges)) {
                *b += c as f64;
            }
        }
    }
    h
}

/// The histogram the Hellinger distance compares: the speed joints' counts
/// summed, or (`genea2020`) the 2020 script's per-bin wrist share over every
/// joint but the first two; Err names the bins where that share is undefined.
fn speed_histogram(l: &Loaded, e: &Evaluation) -> Result<Vec<f64>, String> {
    let h = joint_histograms(l, e);
    let wrists: Vec<usize> = e
        .speed_joints
        .iter()
        .filter_map(|n| e.joints.iter().position(|j| j == n))
        .collect();
    if !e.genea2020 {
        let mut sum = vec![0.0; h.first().map_or(0, Vec::len)];
        for &j in &wrists {
            for (s, c) in sum.iter_mut().zip(&h[j]) {
                *s += c;
            }
        }
        return Ok(sum);
    }
    let all: Vec<usize> = (2.min(h.len())..h.len()).collect();
    wrist_share(&h, &wrists, &all).map_err(|bins| {
        let shown: Vec<String> = bins.iter().map(|b| format!("{b}-{} cm/s", b + 1)).collect();
        format!("undefined: no speeds in bins {}", shown.join(", "))
    })
}

/// Score every system against the reference; write `metrics.parquet` and
/// `report.md` into `e.out`; returns the report.
pub fn evaluate(e: &Evaluation) -> Result<String, PipelineError> {
    let stems: Vec<String> = bvh_files(&e.reference)?.into_keys().collect();
    let natural = load(&e.reference, &stems, e)?;
    if natural.sequences.is_empty() {
        return Err(PipelineError::Other(format!(
            "no natural motion could be scored:\n  {}",
            natural.problems.join("\n  ")
        )));
    }
    for j in &e.speed_joints {
        if !e.joints.contains(j) {
            return Err(PipelineError::Other(format!(
                "speed joint '{j}' is not among the evaluated joints ({})",
                e.joints.join(", ")
            )));
        }
    }
    let natural_hist = speed_histogram(&natural, e);
    let hist_name = if e.genea2020 {
        "hellinger_speed_genea2020"
    } else {
        "hellinger_speed"
    };
    let mut systems = vec![("natural".to_string(), e.reference.clone())];
    systems.extend(e.systems.iter().cloned());
    let mut rows = Vec::new();
    let mut report = String::from(
        "# Objective evaluation\n\nGENEA 2020 numerical measures (positions in cm, hip-centred, \
         at the frame rate below). AJ, AA, CCA: mean +- population std over sequences; \
         Hellinger: distance of the wrists' speed histogram (1 cm/s bins) to natural motion's.\n\n",
    );
    report.push_str(&format!(
        "fps {}, joints {}\n\n| system | sequences | AJ (cm/s^3) | AA (cm/s^2) | Hellinger (speed) | CCA |\n|---|---|---|---|---|---|\n",
        e.fps,
        e.joints.join(", ")
    ));
    let mut problems = natural.problems.clone();
    for (name, dir) in &systems {
        // The reference is scored as it was loaded, not read again.
        let loaded;
        let l = if name == "natural" {
            &natural
        } else {
            loaded = load(dir, &stems, e)?;
            problems.extend(loaded.problems.iter().cloned());
            &loaded
        };
        if e.save_positions {
            let dir = e.out.join("positions").join(name);
            std::fs::create_dir_all(&dir).map_err(PipelineError::io(&dir))?;
            for (stem, p) in &l.sequences {
                let shape = [p.frames(), p.joints.len(), 3];
                write_atomic(&dir.join(format!("{stem}.npy")), &npy(&shape, &p.values))?;
            }
        }
        let row = |sequence: Option<&str>, metric: &str, value: f64, unit: &str| MetricRow {
            system: name.clone(),
            split: None,
            sequence: sequence.map(str::to_string),
            metric: metric.to_string(),
            value,
            unit: unit.to_string(),
        };
        let (mut aj, mut aa, mut cca) = (Vec::new(), Vec::new(), Vec::new());
        for (stem, p) in &l.sequences {
            let j = mean_derivative_norm(p, 3);
            let a = mean_derivative_norm(p, 2);
            aj.push(j.iter().sum::<f64>() / j.len() as f64);
            aa.push(a.iter().sum::<f64>() / a.len() as f64);
            rows.push(row(Some(stem), "aj", *aj.last().expect("pushed"), "cm/s^3"));
            rows.push(row(Some(stem), "aa", *aa.last().expect("pushed"), "cm/s^2"));
            if let Some(n) = natural.sequences.get(stem) {
                let frames = n.frames().min(p.frames());
                let w = p.width();
                // The 2020 scripts' CCA(n_components=1, max_iter=1500), tol 1e-6.
                let (a, b) = (&n.values[..frames * w], &p.values[..frames * w]);
                let r = genea_cca(a, w, b, w, 1500, 1e-6);
                match r {
                    Some(r) => {
                        cca.push(r);
                        rows.push(row(Some(stem), "cca", r, ""));
                    }
                    None => {
                        problems.push(format!("{name}/{stem}: CCA undefined (constant motion)"))
                    }
                }
            }
        }
        let hell = match (&natural_hist, speed_histogram(l, e)) {
            (Ok(a), Ok(b)) => hellinger(a, &b).ok_or_else(|| "undefined (no speeds)".to_string()),
            (Err(why), _) => Err(format!("{why} (natural)")),
            (_, Err(why)) => Err(why),
        };
        if let Ok(h) = hell {
            rows.push(row(None, hist_name, h, ""));
        }
        let (ajm, ajs) = mean_std(&aj);
        let (aam, aas) = mean_std(&aa);
        rows.push(row(None, "aj", ajm, "cm/s^3"));
        rows.push(row(None, "aa", aam, "cm/s^2"));
        let cca_cell = if cca.is_empty() {
            "undefined".to_string()
        } else {
            let (m, s) = mean_std(&cca);
            rows.push(row(None, "cca", m, ""));
            format!("{m:.3} +- {s:.3}")
        };
        report.push_str(&format!(
            "| {name} | {} | {ajm:.1} +- {ajs:.1} | {aam:.1} +- {aas:.1} | {} | {cca_cell} |\n",
            l.sequences.len(),
            hell.map_or_else(|why| why, |h| format!("{h:.4}")),
        ));
    }
    if !problems.is_empty() {
        report.push_str("\nLeft out:\n\n");
        for p in &problems {
            report.push_str(&format!("- {p}\n"));
        }
    }
    std::fs::create_dir_all(&e.out).map_err(PipelineError::io(&e.out))?;
    let bytes = parquet_io::encode(&metrics_table(&rows), &[])
        .map_err(|x| PipelineError::Other(format!("writing metrics: {x}")))?;
    write_atomic(&e.out.join("metrics.parquet"), &bytes)?;
    write_atomic(&e.out.join("report.md"), report.as_bytes())?;
    Ok(report)
}
