//! `gesture evaluate`: the GENEA 2020 objective measures on folders of BVH
//! files (natural motion and any number of systems, matched by file stem),
//! written as a `metrics` table, a `report.md` and PNG plots; and the report
//! pieces only the `evaluate` stage writes (preview GIFs, `summary.txt`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_stages::eval::fgd::{FgdModel, scoring_stride};
use gesture_stages::eval::metrics_table;
use gesture_stages::eval::plots as plot;
use gesture_stages::eval::positions::{Positions, positions};
use gesture_stages::eval::score::{ScoreParams, Scored, Sequences, report_table, score};
use rayon::prelude::*;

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
    /// An FGD encoder artifact folder (`<build>/fgd_model/fgd`): adds the FGD.
    pub fgd_encoder: Option<PathBuf>,
    /// Frames between the FGD's window starts (0: half a window).
    pub fgd_stride: usize,
    /// Write the PNG plots.
    pub plots: bool,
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
    sequences: Sequences,
    problems: Vec<String>,
}

fn load(dir: &Path, stems: &[String], e: &Evaluation) -> Result<Loaded, PipelineError> {
    let files = bvh_files(dir)?;
    let mut out = Loaded {
        sequences: BTreeMap::new(),
        problems: Vec::new(),
    };
    // Parsing and forward kinematics dominate the command's time: one file
    // per task; the results go in in stem order whatever the thread count.
    let read: Vec<(&String, Result<Positions, String>)> = stems
        .par_iter()
        .map(|stem| {
            let Some(path) = files.get(stem) else {
                return (stem, Err(format!("{}: no {stem}.bvh", dir.display())));
            };
            let p = read_bvh(path)
                .and_then(|b| positions(&b, &e.joints, e.fps).map_err(|x| input_error(path, x)))
                .map_err(|x| x.to_string())
                .and_then(|p| {
                    if p.frames() >= 4 {
                        Ok(p)
                    } else {
                        Err(format!("{}: fewer than 4 frames", path.display()))
                    }
                });
            (stem, p)
        })
        .collect();
    for (stem, p) in read {
        match p {
            Ok(p) => {
                out.sequences.insert(stem.clone(), p);
            }
            Err(x) => out.problems.push(x),
        }
    }
    Ok(out)
}

/// The report's text: the table, the notes on the measures, what was left out.
/// `fgd_stride`: the FGD windows' stride as configured (0: half a window).
pub fn report(
    title: &str,
    header: &str,
    scored: &Scored,
    encoder: Option<&FgdModel>,
    fgd_stride: usize,
) -> String {
    let mut r = format!(
        "# {title}\n\nGENEA numerical measures (positions in cm, hip-centred). AJ, AA, CCA: \
         mean +- population std over sequences; Hellinger: distance of the wrists' speed \
         histogram (1 cm/s bins) to natural motion's.\n\n{header}\n\n"
    );
    r.push_str(&report_table(&scored.systems));
    if let Some(m) = encoder {
        r.push_str(&format!(
            "\nFGD: Frechet distance of the embeddings of {}-frame windows (every {} frames) \
             by this build's FGD encoder, trained on the training split's natural motion; \
             FGD (raw): the same distance between the flattened normalised windows. These \
             values compare systems scored with the same encoder only: the published GENEA \
             FGD tables came from an encoder whose weights were never released, so they are \
             not comparable with these.\n",
            m.config.window,
            scoring_stride(m.config.window, fgd_stride)
        ));
    }
    if !scored.problems.is_empty() {
        r.push_str("\nLeft out:\n\n");
        for p in &scored.problems {
            r.push_str(&format!("- {p}\n"));
        }
    }
    r
}

/// The plots of a scoring: files, the report lines that show them, and the
/// plots that could not be drawn.
pub struct Plots {
    /// (file name, PNG bytes).
    pub files: Vec<(String, Vec<u8>)>,
    pub markdown: String,
    pub problems: Vec<String>,
}

/// Draw the plots of a scoring; `suffix` (a split) tags titles and file names.
pub fn plots(scored: &Scored, joints: &[String], suffix: &str) -> Plots {
    let mut files = Vec::new();
    let mut md = String::new();
    let mut problems = Vec::new();
    let split = if suffix.is_empty() {
        String::new()
    } else {
        format!(" ({suffix})")
    };
    let tag = if suffix.is_empty() {
        String::new()
    } else {
        format!("_{suffix}")
    };
    let mut add = |name: String, what: &str, png: Result<Vec<u8>, String>| match png {
        Ok(bytes) => {
            md.push_str(&format!("\n![{what}]({name})\n"));
            files.push((name, bytes));
        }
        Err(e) => problems.push(format!("plot {name}: {e}")),
    };
    let title = format!("Wrist speed histograms{split}");
    add(
        format!("speed_histograms{tag}.png"),
        &title,
        plot::speed_histograms(&scored.systems, &title),
    );
    let title = format!("Mean jerk per joint{split}");
    add(
        format!("joint_jerk{tag}.png"),
        &title,
        plot::joint_jerk(&scored.systems, joints, &title),
    );
    if scored.systems.iter().any(|s| matches!(s.fgd, Some(Ok(_)))) {
        let title = format!("FGD per system{split}");
        add(
            format!("fgd{tag}.png"),
            &title,
            plot::fgd_bars(&scored.systems, &title),
        );
    }
    Plots {
        files,
        markdown: md,
        problems,
    }
}

/// Score every system against the reference; write `metrics.parquet`,
/// `report.md` and the plots into `e.out`; returns the report.
pub fn evaluate(e: &Evaluation) -> Result<String, PipelineError> {
    let stems: Vec<String> = bvh_files(&e.reference)?.into_keys().collect();
    let natural = load(&e.reference, &stems, e)?;
    if natural.sequences.is_empty() {
        return Err(PipelineError::Other(format!(
            "no natural motion could be scored:\n  {}",
            natural.problems.join("\n  ")
        )));
    }
    let encoder = e
        .fgd_encoder
        .as_deref()
        .map(|d| crate::stages::fgd_model::load_model(d).map_err(|x| input_error(d, x)))
        .transpose()?;
    let mut loaded = Vec::new();
    let mut problems = natural.problems.clone();
    for (name, dir) in &e.systems {
        let l = load(dir, &stems, e)?;
        problems.extend(l.problems.iter().cloned());
        loaded.push((name.clone(), l.sequences));
    }
    let mut systems: Vec<(String, &Sequences)> = vec![("natural".to_string(), &natural.sequences)];
    systems.extend(loaded.iter().map(|(n, s)| (n.clone(), s)));
    if e.save_positions {
        for (name, seqs) in &systems {
            let dir = e.out.join("positions").join(name);
            std::fs::create_dir_all(&dir).map_err(PipelineError::io(&dir))?;
            for (stem, p) in seqs.iter() {
                let shape = [p.frames(), p.joints.len(), 3];
                write_atomic(&dir.join(format!("{stem}.npy")), &npy(&shape, &p.values))?;
            }
        }
    }
    let params = ScoreParams {
        speed_joints: e.speed_joints.clone(),
        max_speed: e.max_speed,
        genea2020: e.genea2020,
        fgd_stride: e.fgd_stride,
    };
    let no_groups = BTreeMap::new();
    let mut scored = score(
        &natural.sequences,
        &systems,
        &no_groups,
        &params,
        encoder.as_ref(),
        None,
    )
    .map_err(|x| PipelineError::Other(x.to_string()))?;
    problems.append(&mut scored.problems);
    scored.problems = problems;
    let header = format!("fps {}, joints {}", e.fps, e.joints.join(", "));
    let mut text = report(
        "Objective evaluation",
        &header,
        &scored,
        encoder.as_ref(),
        e.fgd_stride,
    );
    std::fs::create_dir_all(&e.out).map_err(PipelineError::io(&e.out))?;
    if e.plots {
        let p = plots(&scored, &e.joints, "");
        text.push_str(&p.markdown);
        for t in p.problems {
            text.push_str(&format!("\n- {t}\n"));
        }
        for (name, bytes) in p.files {
            write_atomic(&e.out.join(name), &bytes)?;
        }
    }
    let bytes = parquet_io::encode(&metrics_table(&scored.rows), &[])
        .map_err(|x| PipelineError::Other(format!("writing metrics: {x}")))?;
    write_atomic(&e.out.join("metrics.parquet"), &bytes)?;
    write_atomic(&e.out.join("report.md"), text.as_bytes())?;
    Ok(text)
}

/// Sentences the `evaluate` stage's report shows as animations (natural
/// motion beside each model's).
pub const PREVIEW_SENTENCES: usize = 2;

/// One GIF per preview sentence (`preview_<sentence>.gif`) and the report's
/// section showing them.
pub fn preview_section(
    previews: &[(String, Vec<(String, gesture_stages::formats::bvh::Bvh)>)],
    fps: f64,
    files: &mut BTreeMap<String, Vec<u8>>,
    problems: &mut Vec<String>,
) -> String {
    use gesture_stages::preview::{Motion, PreviewParams, Scene, gif};
    if previews.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "\n## Previews\n\nStick figures (front and side views) of natural motion and each \
         model's prediction for the first sentences of the split, at the frame grid's rate \
         (`gesture preview` draws any BVH files the same way).\n\n",
    );
    for (sentence, motions) in previews {
        let scene = Scene {
            motions: motions
                .iter()
                .map(|(name, bvh)| Motion { name, bvh })
                .collect(),
            words: &[],
            loudness: None,
        };
        let params = PreviewParams {
            fps: fps.min(20.0),
            ..PreviewParams::default()
        };
        match gif(&scene, &params) {
            Ok((bytes, _)) => {
                let name = format!("preview_{sentence}.gif");
                let labels: Vec<&str> = motions.iter().map(|(n, _)| n.as_str()).collect();
                out.push_str(&format!(
                    "{sentence} ({}):\n\n![{sentence}]({name})\n\n",
                    labels.join(", ")
                ));
                files.insert(name, bytes);
            }
            Err(e) => problems.push(format!("preview of {sentence}: {e}")),
        }
    }
    out
}

/// The evaluation's few headline figures, as `make demo` prints them.
pub const SUMMARY_FILE: &str = "summary.txt";

/// Five lines: per measure, the full model against the controls and the
/// ablations, on the test split (the dev split's FGD last).
pub fn summary_text(stats: &BTreeMap<String, f64>, splits: &[String]) -> String {
    let split = splits
        .iter()
        .find(|s| *s == "test")
        .or(splits.last())
        .map_or("test", String::as_str);
    let line = |label: &str, key: &str, split: &str, digits: usize, note: &str| {
        let prefix = format!("{key}_{split}_");
        let mut parts: Vec<(String, f64)> = stats
            .iter()
            .filter_map(|(k, v)| k.strip_prefix(&prefix).map(|n| (n.to_string(), *v)))
            .filter(|(n, _)| n != "dae_reconstruction" && (key == "beat" || n != "natural"))
            .collect();
        // The model first, then the others by name.
        parts.sort_by_key(|(n, _)| (n != "model", n.clone()));
        let values: Vec<String> = parts
            .iter()
            .map(|(n, v)| format!("{n} {v:.digits$}"))
            .collect();
        format!(
            "{label:<18}{}{note}\n",
            if values.is_empty() {
                "not scored".to_string()
            } else {
                values.join(" | ")
            }
        )
    };
    let sentences = stats
        .get(&format!("sentences_{split}"))
        .copied()
        .unwrap_or(0.0);
    let mut out = format!("{split} split, {sentences} sentences:\n");
    out += &line("  FGD", "fgd", split, 2, " (lower is better)");
    out += &line("  code MSE", "code_mse", split, 4, " (lower is better)");
    out += &line(
        "  beat timing",
        "beat",
        split,
        3,
        " (1: on the beats, 0.5: unrelated)",
    );
    if let Some(dev) = splits.iter().find(|s| s.as_str() != split) {
        out += &line(&format!("  FGD, {dev}"), "fgd", dev, 2, "");
    }
    out
}
