//! `gesture evaluate`: the GENEA 2020 objective measures on folders of BVH
//! files or SMPL-X / SMPL-H `.npz` (natural motion and any number of
//! systems, matched by file stem; an npz's positions through
//! `--body-model`) and the GENEA Leaderboard's weight-free measures
//! ([`super::leaderboard`]), written as a `metrics` table, a `report.md` and
//! PNG plots; and the report pieces only the `evaluate` stage writes
//! (preview GIFs, `summary.txt`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use gesture_eval::eval::fgd::FgdModel;
use gesture_eval::eval::metrics_table;
use gesture_eval::eval::positions::{Positions, positions};
use gesture_eval::eval::score::{ScoreParams, Sequences, score};
use rayon::prelude::*;

use crate::commands::leaderboard::{Rotations, load_rotations, rotations_of, table as board_table};
use crate::commands::tools::input_error;
use crate::engine::fit::Artifact;
use crate::engine::fsutil::write_atomic;
use crate::engine::parquet_io;
use crate::error::PipelineError;
use crate::stages::evaluate_card::{CardSplit, card_header, results_card};
use crate::stages::evaluate_report::{plots, report};
use crate::stages::evaluate_uncertainty::{
    plausibility_measures, speech_measures, uncertainty_section,
};
use gesture_eval::eval::mismatch::{BeatRotations, BeatSequences};
use gesture_eval::eval::plausibility::Reference;
use gesture_eval::eval::speech::{SPEECH_RATE, Speech};
use gesture_eval::eval::uncertainty::{Replicates, Units, attach, comparisons, score_replicates};
use gesture_formats::smpl::BodyModel;
use gesture_motion::source::{SourceMotion, is_npz};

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
    /// The body model that places an npz's joints (none: an npz folder gets
    /// the rotation measures only).
    pub body_model: Option<PathBuf>,
    /// A folder of `<stem>.wav` speech: adds BC, the beat score and the mismatch test.
    pub audio: Option<PathBuf>,
    /// Bootstrap draws of every interval.
    pub replicates: usize,
    /// Seed of the draws.
    pub seed: u64,
}

/// The speech of `stems` from `dir` at BC's 16 kHz; unreadable or missing
/// files go to `problems`.
fn load_speech(dir: &Path, stems: &[String], problems: &mut Vec<String>) -> Speech {
    let read = |stem: &String| -> Result<Vec<f32>, String> {
        let path = dir.join(format!("{stem}.wav"));
        let bytes = std::fs::read(&path).map_err(|x| format!("{}: {x}", path.display()))?;
        let (y, sr) = gesture_formats::wav::read_mono(&bytes)
            .map_err(|x| format!("{}: {x}", path.display()))?;
        gesture_signal::audio::resample(&y, sr, SPEECH_RATE)
            .map_err(|x| format!("{}: {x}", path.display()))
    };
    let read: Vec<(String, Result<Vec<f32>, String>)> =
        stems.par_iter().map(|s| (s.clone(), read(s))).collect();
    let mut out = Speech::new();
    for (stem, r) in read {
        match r {
            Ok(y) => {
                out.insert(stem, y);
            }
            Err(x) => problems.push(format!("speech measures: {x}")),
        }
    }
    out
}

/// Intervals on `rows`, the verdicts of every system against the others,
/// and their report section; writes `results.json` and opens `text` with
/// the card.
fn finish(
    e: &Evaluation,
    rows: &mut [gesture_eval::eval::MetricRow],
    reps: &Replicates,
    files: &BTreeMap<String, PathBuf>,
    text: &mut String,
) -> Result<(), PipelineError> {
    attach(rows, reps);
    let under_test: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in rows
            .iter()
            .filter(|r| r.system != "natural" && !r.system.starts_with("null_"))
        {
            if !v.contains(&r.system) {
                v.push(r.system.clone());
            }
        }
        v
    };
    let compared = comparisons(rows, reps, &under_test);
    text.push_str(&uncertainty_section(rows, &compared, e.replicates));
    let mut sequences = Vec::new();
    for (stem, path) in files {
        let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
        sequences.push((stem.clone(), blake3::hash(&bytes).to_hex().to_string()));
    }
    let split = CardSplit {
        name: "reference".to_string(),
        sequences,
    };
    let params = serde_json::json!({
        "reference": e.reference, "systems": e.systems, "fps": e.fps, "joints": e.joints,
        "speed_joints": e.speed_joints, "max_speed": e.max_speed, "genea2020": e.genea2020,
        "fgd_encoder": e.fgd_encoder, "fgd_stride": e.fgd_stride, "body_model": e.body_model,
        "audio": e.audio, "replicates": e.replicates, "seed": e.seed,
    });
    let card = results_card(&params, &[split], rows, &compared, e.replicates, e.seed);
    let head = card_header(&card);
    *text = match text.split_once('\n') {
        Some((title, rest)) => format!("{title}\n\n{head}{rest}"),
        None => format!("{head}{text}"),
    };
    std::fs::create_dir_all(&e.out).map_err(PipelineError::io(&e.out))?;
    let json = serde_json::to_vec_pretty(&card).expect("the card serialises");
    write_atomic(&e.out.join("results.json"), &json)
}

/// A float64 array of `shape` (C order) in NumPy's .npy format (version
/// 1.0): `gesture_formats::npz`'s writer, byte for byte numpy's.
pub fn npy(shape: &[usize], values: &[f64]) -> Vec<u8> {
    gesture_formats::npz::npy::to_bytes(&gesture_formats::npz::NpyArray {
        shape: shape.to_vec(),
        data: gesture_formats::npz::NpyData::F64(values.to_vec()),
    })
}

/// The motion files of `dir` by stem: `.bvh`, or `.npz` where no BVH has
/// the stem.
fn motion_files(dir: &Path) -> Result<BTreeMap<String, PathBuf>, PipelineError> {
    let mut out: BTreeMap<String, PathBuf> = BTreeMap::new();
    for e in std::fs::read_dir(dir).map_err(PipelineError::io(dir))? {
        let p = e.map_err(PipelineError::io(dir))?.path();
        let ext = p
            .extension()
            .and_then(|x| x.to_str())
            .unwrap_or("")
            .to_ascii_lowercase();
        let Some(stem) = p.file_stem().and_then(|s| s.to_str()) else {
            continue;
        };
        let bvh_there = out
            .get(stem)
            .is_some_and(|q| !is_npz(&q.display().to_string()));
        if ext == "bvh" || (ext == "npz" && !bvh_there) {
            out.insert(stem.to_string(), p.clone());
        }
    }
    if out.is_empty() {
        return Err(PipelineError::Other(format!(
            "{}: no .bvh or .npz files",
            dir.display()
        )));
    }
    Ok(out)
}

/// One system's positions and rotations by sequence (each file parsed
/// once), and the files that could not be read.
struct Loaded {
    sequences: Sequences,
    rotations: Rotations,
    beats: BeatSequences,
    problems: Vec<String>,
}

fn load(
    dir: &Path,
    stems: &[String],
    e: &Evaluation,
    body: Option<&BodyModel>,
) -> Result<Loaded, PipelineError> {
    let files = motion_files(dir)?;
    let mut out = Loaded {
        sequences: BTreeMap::new(),
        rotations: BTreeMap::new(),
        beats: BTreeMap::new(),
        problems: Vec::new(),
    };
    // Parsing and forward kinematics dominate the command's time: one file
    // per task; the results go in in stem order whatever the thread count.
    type Read = Result<(Positions, (Vec<f64>, usize), BeatRotations), String>;
    let read: Vec<(&String, Read)> = stems
        .par_iter()
        .map(|stem| {
            let Some(path) = files.get(stem) else {
                return (
                    stem,
                    Err(format!("{}: no {stem}.bvh or .npz", dir.display())),
                );
            };
            let parsed = std::fs::read(path)
                .map_err(|x| format!("{}: {x}", path.display()))
                .and_then(|b| {
                    SourceMotion::parse(&path.display().to_string(), &b).map_err(|x| x.to_string())
                });
            let p = parsed.and_then(|m| {
                let r = rotations_of(&m, path, &e.joints, e.fps).map_err(|x| x.to_string())?;
                let beats = beat_rotations(&m, &r, path, &e.joints, e.fps)?;
                let b = m.skeleton(body).map_err(|x| x.to_string())?;
                let p = positions(&b, &e.joints, e.fps)
                    .map_err(|x| input_error(path, x).to_string())?;
                if p.frames() >= 4 {
                    Ok((p, r, beats))
                } else {
                    Err(format!("{}: fewer than 4 frames", path.display()))
                }
            });
            (stem, p)
        })
        .collect();
    for (stem, p) in read {
        match p {
            Ok((p, r, beats)) => {
                out.sequences.insert(stem.clone(), p);
                out.rotations.insert(stem.clone(), r);
                out.beats.insert(stem.clone(), beats);
            }
            Err(x) => out.problems.push(x),
        }
    }
    Ok(out)
}

/// The mismatch test's local rotations of `m` (read from `path`): the
/// evaluated joints but the root, on the evaluation's grid; a BVH's are
/// columns of its Leaderboard rotations `r`.
fn beat_rotations(
    m: &SourceMotion,
    r: &(Vec<f64>, usize),
    path: &Path,
    joints: &[String],
    fps: f64,
) -> Result<BeatRotations, String> {
    let columns: Vec<usize> = (1..joints.len()).collect();
    if let SourceMotion::Bvh(_) = m {
        return Ok(BeatRotations::select(&r.0, r.1 / 3, &columns, fps));
    }
    let ids = m
        .select_joints(&joints[1.min(joints.len())..])
        .map_err(|x| input_error(path, x).to_string())?;
    let g = m.sample_on_grid(&ids, fps, m.grid_frames(fps));
    Ok(BeatRotations::select(
        &g.expmap,
        ids.len(),
        &(0..ids.len()).collect::<Vec<_>>(),
        fps,
    ))
}

/// The default evaluated and speed joints for the folder `reference`: the
/// GENEA 2020 set and its wrists, or for a folder of `.npz` only their
/// smplx names (the built-in `data/smpl.toml` layer's, as the pipeline uses).
pub fn default_joints(reference: &Path) -> (Vec<String>, Vec<String>) {
    let npz_only =
        motion_files(reference).is_ok_and(|f| f.values().all(|p| is_npz(&p.display().to_string())));
    let c = if npz_only {
        crate::engine::config::Config::from_toml(
            crate::engine::config::SMPL_CONFIG,
            "data/smpl.toml",
        )
        .unwrap_or_default()
    } else {
        crate::engine::config::Config::default()
    };
    (c.evaluate.joints, c.evaluate.speed_joints)
}

/// What the command's Leaderboard rotations are.
const ROTATIONS: &str = "an npz's axis-angles of every joint at its own rate, a BVH's exp maps \
                         of the evaluated joints at the evaluation's rate";

/// Score every system against the reference; write `metrics.parquet`,
/// `report.md` and the plots into `e.out`; returns the report.
pub fn evaluate(e: &Evaluation) -> Result<String, PipelineError> {
    let reference_files = motion_files(&e.reference)?;
    let stems: Vec<String> = reference_files.keys().cloned().collect();
    let units = Units::new(stems.clone(), e.replicates, e.seed);
    let body = e
        .body_model
        .as_deref()
        .map(crate::commands::convert::load_body_model)
        .transpose()?;
    let mut board_problems = Vec::new();
    let npz_only = reference_files
        .values()
        .all(|p| is_npz(&p.display().to_string()));
    if npz_only && body.is_none() {
        // The Leaderboard's rotation measures need no skeleton.
        let mut rotations = vec![(
            "natural".to_string(),
            load_rotations(
                &reference_files,
                &stems,
                &e.joints,
                e.fps,
                &mut board_problems,
            ),
        )];
        for (name, dir) in &e.systems {
            let files = motion_files(dir)?;
            rotations.push((
                name.clone(),
                load_rotations(&files, &stems, &e.joints, e.fps, &mut board_problems),
            ));
        }
        let (mut rows, md, reps) = board_table(
            &rotations,
            &[],
            None,
            ROTATIONS,
            &units,
            &mut board_problems,
        );
        let mut text = String::from(
            "# Objective evaluation\n\nSMPL motion without --body-model: no joint positions, so the \
             GENEA 2020 measures and L1-div are left out; the rotation measures follow.\n",
        );
        text += &md;
        finish(e, &mut rows, &reps, &reference_files, &mut text)?;
        for p in &board_problems {
            text += &format!("\n- {p}\n");
        }
        std::fs::create_dir_all(&e.out).map_err(PipelineError::io(&e.out))?;
        let bytes = parquet_io::encode(&metrics_table(&rows), &[])
            .map_err(|x| PipelineError::Other(format!("writing metrics: {x}")))?;
        write_atomic(&e.out.join("metrics.parquet"), &bytes)?;
        write_atomic(&e.out.join("report.md"), text.as_bytes())?;
        return Ok(text);
    }
    let natural = load(&e.reference, &stems, e, body.as_ref())?;
    if natural.sequences.is_empty() {
        return Err(PipelineError::Other(format!(
            "no natural motion could be scored:\n  {}",
            natural.problems.join("\n  ")
        )));
    }
    let encoder = e
        .fgd_encoder
        .as_deref()
        .map(|d| FgdModel::load(d).map_err(|x| input_error(d, x)))
        .transpose()?;
    let mut loaded = Vec::new();
    let mut problems = natural.problems.clone();
    for (name, dir) in &e.systems {
        let l = load(dir, &stems, e, body.as_ref())?;
        problems.extend(l.problems.iter().cloned());
        loaded.push((name.clone(), (l.sequences, l.rotations, l.beats)));
    }
    let mut rotations = vec![("natural".to_string(), natural.rotations.clone())];
    for (name, l) in &loaded {
        rotations.push((name.clone(), l.1.clone()));
    }
    let mut systems: Vec<(String, &Sequences)> = vec![("natural".to_string(), &natural.sequences)];
    systems.extend(loaded.iter().map(|(n, s)| (n.clone(), &s.0)));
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
    let (board_rows, board_md, mut reps) = board_table(
        &rotations,
        &systems,
        None,
        ROTATIONS,
        &units,
        &mut board_problems,
    );
    text.push_str(&board_md);
    scored.rows.extend(board_rows);
    reps.extend(
        score_replicates(
            &units,
            &scored.rows,
            &natural.sequences,
            &systems,
            &no_groups,
            &params,
            encoder.as_ref(),
            e.seed,
        )
        .map_err(|x| PipelineError::Other(x.to_string()))?,
    );
    let dim = rotations[0].1.values().next().map_or(0, |r| r.1);
    let reference = Reference::new(
        natural.sequences.values(),
        rotations[0].1.values().map(|r| r.0.as_slice()),
        dim,
    );
    let (rows, r, md) = plausibility_measures(&systems, &rotations, &reference, &units, None);
    scored.rows.extend(rows);
    reps.extend(r);
    text.push_str(&md);
    if let Some(dir) = &e.audio {
        let speech = load_speech(dir, &stems, &mut board_problems);
        let mut beats = vec![&natural.beats];
        beats.extend(loaded.iter().map(|(_, l)| &l.2));
        let (rows, r, md) =
            speech_measures(&systems, &beats, &speech, &units, None, &natural.sequences);
        scored.rows.extend(rows);
        reps.extend(r);
        text.push_str(&md);
    }
    finish(e, &mut scored.rows, &reps, &reference_files, &mut text)?;
    for p in &board_problems {
        text.push_str(&format!("\n- {p}\n"));
    }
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
