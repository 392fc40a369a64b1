//! One-file tools for data engineers: `gesture bvh2features` and
//! `gesture features2bvh` (the baselines' bvh2features / features2bvh).

use std::path::{Path, PathBuf};

use arrow_array::{Array, Float64Array, StringArray};
use gesture_formats::bvh::{self, Bvh};
use gesture_motion::motion;
use gesture_motion::motion::inverse::{self, InverseParams};
use gesture_motion::source::{SourceMotion, is_npz};
use gesture_schemas::{
    FORMAT_VERSION, META_FORMAT_VERSION, META_SCHEMA_VERSION, META_TABLE, MOTION,
};
use gesture_stages::tables::motion_table::{self, JOINTS_KEY};

use crate::engine::fit::Artifact;
use crate::engine::fsutil::write_atomic;
use crate::engine::parquet_io;
use crate::error::PipelineError;
use gesture_nn::dae::model::DaeModel;

pub(crate) fn read_bvh(path: &Path) -> Result<Bvh, PipelineError> {
    let text = std::fs::read(path).map_err(PipelineError::io(path))?;
    bvh::parse(&String::from_utf8_lossy(&text))
        .map_err(|e| PipelineError::Other(e.in_file(&path.display().to_string()).to_string()))
}

pub(crate) fn input_error(path: &Path, e: gesture_core::InputError) -> PipelineError {
    PipelineError::Other(e.in_file(&path.display().to_string()).to_string())
}

/// BVH or SMPL `.npz` -> motion table (one row per frame, all frames as one
/// sentence named after the file). `fps`: None keeps the source rate.
/// `joints`: None takes the paper's upper body (its 13 smplx equivalents
/// for an `.npz`).
pub fn bvh_to_features(
    input: &Path,
    output: &Path,
    fps: Option<f64>,
    joints: Option<Vec<String>>,
) -> Result<String, PipelineError> {
    let joints = joints.unwrap_or_else(|| {
        let names: &[&str] = if is_npz(&input.display().to_string()) {
            &gesture_motion::smpl::grid::UPPER_BODY
        } else {
            &motion::PAPER_JOINTS
        };
        names.iter().map(|n| n.to_string()).collect()
    });
    let joints = joints.as_slice();
    let bytes = std::fs::read(input).map_err(PipelineError::io(input))?;
    let b = SourceMotion::parse(&input.display().to_string(), &bytes)
        .map_err(|e| PipelineError::Other(e.to_string()))?;
    let ids = b.select_joints(joints).map_err(|e| input_error(input, e))?;
    let fps = fps.unwrap_or_else(|| b.fps());
    let g = b.sample_on_grid(&ids, fps, b.grid_frames(fps));
    let stem = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("motion");
    let batch = motion_table::grid_table(stem, &g).map_err(|e| input_error(input, e))?;
    let meta = [
        (META_TABLE, MOTION.name.to_string()),
        (META_SCHEMA_VERSION, MOTION.version.to_string()),
        (META_FORMAT_VERSION, FORMAT_VERSION.to_string()),
        (JOINTS_KEY, joints.join(",")),
    ];
    let bytes = parquet_io::encode(&batch, &meta).map_err(|m| PipelineError::Parquet {
        path: output.to_path_buf(),
        message: m,
    })?;
    write_atomic(output, &bytes)?;
    Ok(format!(
        "{}: {} frames at {fps} fps, {} joints -> {}",
        input.display(),
        g.frames,
        ids.len(),
        output.display()
    ))
}

pub struct Features2Bvh<'a> {
    pub input: &'a Path,
    pub skeleton: &'a Path,
    pub output: &'a Path,
    pub fps: Option<f64>,
    pub smooth: Option<(usize, usize)>,
    pub sentence: Option<&'a str>,
    pub reference_pose: Option<PathBuf>,
    /// Use the mean pose of the reference's frames instead of its first frame.
    pub mean_pose: bool,
    /// A DAE artifact folder: the input holds codes (`code`), decoded with it.
    pub dae: Option<&'a Path>,
}

/// Motion table -> BVH on the skeleton of `skeleton`, unselected channels
/// from the reference pose (its first frame).
pub fn features_to_bvh(a: &Features2Bvh<'_>) -> Result<String, PipelineError> {
    let batch = parquet_io::read(a.input)?;
    let info = parquet_io::file_info(a.input)?;
    let dae = a
        .dae
        .map(|d| DaeModel::load(d).map_err(|e| input_error(d, e)))
        .transpose()?;
    let joints: Vec<String> = match &dae {
        Some(m) => m.joints.clone(),
        None => info
            .key_values
            .iter()
            .find(|(k, _)| k == JOINTS_KEY)
            .map(|(_, v)| v.split(',').map(str::to_string).collect())
            .unwrap_or_else(|| motion::PAPER_JOINTS.map(String::from).to_vec()),
    };
    let other = |m: String| PipelineError::Other(format!("{}: {m}", a.input.display()));
    let sentences = batch
        .column_by_name("sentence_id")
        .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned())
        .ok_or_else(|| other("no sentence_id column: not a motion table".into()))?;
    let mut ids: Vec<&str> = (0..sentences.len()).map(|i| sentences.value(i)).collect();
    ids.dedup();
    let chosen = match (a.sentence, ids.as_slice()) {
        (Some(s), _) if ids.contains(&s) => s.to_string(),
        (Some(s), _) => {
            return Err(other(format!(
                "no sentence '{s}'; it holds: {}",
                ids.join(", ")
            )));
        }
        (None, [one]) => one.to_string(),
        (None, []) => return Err(other("no rows".into())),
        (None, many) => {
            return Err(other(format!(
                "holds {} sentences; pick one with --sentence ({}, ...)",
                many.len(),
                many[0]
            )));
        }
    };
    let mask: arrow_array::BooleanArray = (0..sentences.len())
        .map(|i| Some(sentences.value(i) == chosen))
        .collect();
    let rows = arrow_select::filter::filter_record_batch(&batch, &mask)
        .map_err(|e| other(e.to_string()))?;
    let (expmap, width) = match &dae {
        Some(m) => {
            let (codes, width) = gesture_core::columns::float_list(&rows, "code", "code")
                .map_err(|e| input_error(a.input, e))?;
            let decoded = m
                .decode(&codes, width)
                .map_err(|e| input_error(a.input, e))?;
            (decoded.into_iter().map(f64::from).collect(), m.config.input)
        }
        None => motion_table::expmap_rows(&rows).map_err(|e| input_error(a.input, e))?,
    };
    if width != joints.len() * 3 {
        return Err(other(format!(
            "expmap rows have {width} values; joints {} need {}",
            joints.join(","),
            joints.len() * 3
        )));
    }
    let times = rows
        .column_by_name("time_s")
        .and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned());
    let fps_in = match times {
        Some(t) if t.len() >= 2 && t.value(1) > t.value(0) => 1.0 / (t.value(1) - t.value(0)),
        _ => {
            return Err(other(
                "needs at least two frames with increasing time_s to know its frame rate".into(),
            ));
        }
    };
    let npz_skeleton = is_npz(&a.skeleton.display().to_string());
    if npz_skeleton != is_npz(&a.output.display().to_string()) {
        let (skeleton, writes) = if npz_skeleton {
            ("an .npz", ".npz")
        } else {
            ("a BVH", "a BVH")
        };
        return Err(other(format!(
            "{skeleton} skeleton writes {writes}: -o {} names the other form",
            a.output.display()
        )));
    }
    if npz_skeleton {
        return features_to_npz(a, &joints, &expmap, fps_in, &chosen);
    }
    let skeleton = read_bvh(a.skeleton)?;
    let reference = match &a.reference_pose {
        Some(p) => read_bvh(p)?,
        None => skeleton.clone(),
    };
    if reference.num_frames() == 0
        || reference.channels_per_frame() != skeleton.channels_per_frame()
    {
        return Err(PipelineError::Other(
            "reference pose must have a frame of the skeleton's channels".into(),
        ));
    }
    let ids = motion::select_joints(&skeleton, &joints).map_err(|e| input_error(a.skeleton, e))?;
    let p = InverseParams {
        fps_in,
        fps_out: a.fps.unwrap_or_else(|| skeleton.fps()),
        smooth: a.smooth,
    };
    let out = inverse::expmaps_to_bvh(&skeleton, &ids, &expmap, reference.frame(0), &p)
        .map_err(|e| input_error(a.input, e))?;
    write_atomic(a.output, bvh::write(&out).as_bytes())?;
    Ok(format!(
        "{} ({chosen}, {} frames at {fps_in:.3} fps) -> {}: {} frames at {} fps",
        a.input.display(),
        expmap.len() / width.max(1),
        a.output.display(),
        out.num_frames(),
        p.fps_out
    ))
}

fn read_smpl(path: &Path) -> Result<gesture_formats::smpl::SmplMotion, PipelineError> {
    let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
    gesture_formats::npz::read(&bytes)
        .and_then(gesture_formats::smpl::parse_motion)
        .map_err(|e| input_error(path, e))
}

/// [`features_to_bvh`] on an SMPL `.npz` skeleton: an `.npz` of its keys,
/// shapes and dtypes at the output rate (default the skeleton file's),
/// the table's joints from their exp maps (canonical axis-angle), every
/// other joint and `trans` from the reference pose (its first frame, or
/// its mean with `--mean-pose`), its other per-frame keys cut or held.
fn features_to_npz(
    a: &Features2Bvh<'_>,
    joints: &[String],
    expmap: &[f64],
    fps_in: f64,
    chosen: &str,
) -> Result<String, PipelineError> {
    use gesture_motion::smpl::grid;
    let other = |m: String| PipelineError::Other(format!("{}: {m}", a.output.display()));
    if a.smooth.is_some() {
        return Err(other("--smooth is for BVH output".into()));
    }
    let skeleton = read_smpl(a.skeleton)?;
    let reference = match &a.reference_pose {
        Some(p) => read_smpl(p)?,
        None => skeleton.clone(),
    };
    if reference.body != skeleton.body || reference.frames == 0 {
        return Err(other(format!(
            "the reference pose must be a take of the skeleton's body ({}) with a frame",
            skeleton.body.name()
        )));
    }
    let width = reference.body.joints().len() * 3;
    let (pose, trans) = if a.mean_pose {
        let m = gesture_formats::smpl::mean_take(&reference, grid::mean_pose(&reference))
            .map_err(|e| input_error(a.skeleton, e))?;
        (m.poses, m.trans)
    } else {
        (
            reference.poses[..width].to_vec(),
            reference.trans[..3].to_vec(),
        )
    };
    let ids = grid::select_joints(skeleton.body, joints).map_err(|e| input_error(a.skeleton, e))?;
    let fps_out = a.fps.unwrap_or(skeleton.fps);
    let n_in = expmap.len() / (joints.len() * 3).max(1);
    let frames = if n_in == 0 {
        0
    } else {
        (((n_in - 1) as f64 / fps_in) * fps_out + 1e-6).floor() as usize + 1
    };
    let poses = grid::poses_from_grid(&pose, &ids, expmap, fps_in, fps_out, frames)
        .map_err(|e| input_error(a.input, e))?;
    let trans: Vec<f64> = (0..frames).flat_map(|_| trans.iter().copied()).collect();
    let npz = gesture_formats::smpl::motion_npz(
        Some(&skeleton),
        skeleton.body,
        frames,
        fps_out,
        poses,
        trans,
    )
    .map_err(|e| input_error(a.output, e))?;
    let bytes = gesture_formats::npz::write(&npz).map_err(|e| input_error(a.output, e))?;
    write_atomic(a.output, &bytes)?;
    Ok(format!(
        "{} ({chosen}, {n_in} frames at {fps_in:.3} fps) -> {}: {} {frames} frames at {fps_out} fps",
        a.input.display(),
        a.output.display(),
        skeleton.body.name()
    ))
}

/// Seed of the demo corpus's motion (per recording, mixed with its name).
pub const DEMO_MOTION_SEED: u64 = 2020;

/// Write `Motion/NAME.bvh` for every recording of a corpus that has an exact
/// alignment (`Alignments/NAME.TextGrid`), its audio and its transcript: the
/// demo corpus's procedural motion (`gesture_motion::demo_motion`); and
/// `Beats/NAME.csv`, the beats it planted (for the beat-timing score).
pub fn demo_motion(data: &Path) -> Result<String, PipelineError> {
    use gesture_eval::eval::beats::{BEATS_DIR, BeatMark, beats_csv};
    use gesture_formats::{textgrid, transcript, wav};
    use gesture_motion::demo_motion;
    let dir = data.join("Alignments");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .map_err(PipelineError::io(&dir))?
        .flatten()
        .filter_map(|e| {
            e.file_name()
                .to_str()?
                .strip_suffix(".TextGrid")
                .map(str::to_string)
        })
        .collect();
    names.sort();
    let mut report = Vec::new();
    for name in &names {
        let read = |rel: String| {
            std::fs::read(data.join(&rel)).map_err(PipelineError::io(data.join(&rel)))
        };
        let fail = |rel: &str, e: String| {
            PipelineError::Other(format!("{}: {e}", data.join(rel).display()))
        };
        let tg_rel = format!("Alignments/{name}.TextGrid");
        let tg =
            textgrid::parse(&read(tg_rel.clone())?).map_err(|e| fail(&tg_rel, e.to_string()))?;
        let audio_rel = format!("Audio/{name}.wav");
        let (audio, rate) = wav::read_mono(&read(audio_rel.clone())?)
            .map_err(|e| fail(&audio_rel, e.to_string()))?;
        let tr_rel = format!("Transcripts/{name}.json");
        let tr = transcript::parse(&tr_rel, &read(tr_rel.clone())?)
            .map_err(|e| fail(&tr_rel, e.to_string()))?;
        let words: Vec<_> = tg
            .tier("words")
            .map(|t| {
                t.items
                    .iter()
                    .filter(|w| !textgrid::is_silence(&w.text))
                    .collect()
            })
            .unwrap_or_default();
        let written: Vec<_> = tr.words().collect();
        if words.len() != written.len() {
            return Err(fail(
                &tg_rel,
                format!(
                    "{} words, the transcript has {}",
                    words.len(),
                    written.len()
                ),
            ));
        }
        let ends: Vec<f64> = written
            .iter()
            .zip(&words)
            .filter(|(w, _)| w.word.ends_with(['.', '?', '!']))
            .map(|(_, g)| g.xmax)
            .collect();
        let (b, beats) = demo_motion::generate(
            &tg,
            &audio,
            rate,
            &ends,
            gesture_core::rng::seed_of(name, DEMO_MOTION_SEED),
        )
        .map_err(|e| fail(&tg_rel, e))?;
        let out = data.join(format!("Motion/{name}.bvh"));
        write_atomic(&out, bvh::write(&b).as_bytes())?;
        // The planted beats, which the evaluation's beat-timing score reads.
        let marks: Vec<BeatMark> = beats
            .iter()
            .map(|b| BeatMark {
                onset_s: b.onset_s,
                hand: b.hand.name().to_string(),
            })
            .collect();
        let out = data.join(format!("{BEATS_DIR}/{name}.csv"));
        write_atomic(&out, beats_csv(&marks).as_bytes())?;
        report.push(format!(
            "{name}: {} frames, {} beats",
            b.num_frames(),
            beats.len()
        ));
    }
    Ok(report.join("\n"))
}

/// One WAV file to an audio feature table: every frame at `fps` (20 or 100)
/// as one sentence named after the file.
pub fn audio_features_file(
    input: &Path,
    output: &Path,
    fps: f64,
    params: &gesture_signal::audio::AudioParams,
) -> Result<String, PipelineError> {
    use gesture_formats::wav;
    use gesture_schemas::AUDIO_FEATURES;
    use gesture_signal::audio;
    use gesture_stages::tables::audio_features;
    let bytes = std::fs::read(input).map_err(PipelineError::io(input))?;
    let (samples, rate) = wav::read_mono(&bytes).map_err(|e| input_error(input, e))?;
    let feats = audio::features_100(&samples, rate, params).map_err(|e| input_error(input, e))?;
    let stem = input
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("audio");
    let batch = audio_features::file_table(stem, &feats, fps).map_err(|e| input_error(input, e))?;
    let meta = [
        (META_TABLE, AUDIO_FEATURES.name.to_string()),
        (META_SCHEMA_VERSION, AUDIO_FEATURES.version.to_string()),
        (META_FORMAT_VERSION, FORMAT_VERSION.to_string()),
    ];
    let out = parquet_io::encode(&batch, &meta).map_err(|m| PipelineError::Parquet {
        path: output.to_path_buf(),
        message: m,
    })?;
    write_atomic(output, &out)?;
    let voiced = feats.voiced.iter().filter(|&&v| v).count();
    Ok(format!(
        "{}: {:.2} s at {rate} Hz -> {} frames at {fps} fps ({}% of 10 ms frames voiced) -> {}",
        input.display(),
        samples.len() as f64 / f64::from(rate),
        batch.num_rows(),
        100 * voiced / feats.len().max(1),
        output.display()
    ))
}

/// `gesture bench-step`: the median of `steps` training steps of `model`
/// (bilstm | dae) at `batch`, after `warmup` untimed steps, as a line of text
/// or one JSON object.
pub fn bench_step(
    model: &str,
    lstm: &str,
    batch: usize,
    steps: usize,
    warmup: usize,
    json: bool,
) -> Result<String, PipelineError> {
    use gesture_nn::models::bilstm::LstmImpl;
    use gesture_nn::step_bench::{Network, median, time};
    let network = Network::parse(model)
        .ok_or_else(|| PipelineError::Other(format!("--model {model}: bilstm or dae")))?;
    let lstm_impl = LstmImpl::parse(lstm)
        .ok_or_else(|| PipelineError::Other(format!("--lstm {lstm}: auto or unfused")))?;
    if batch == 0 || steps == 0 {
        return Err(PipelineError::Other(
            "--batch and --steps must be at least 1".into(),
        ));
    }
    let times = time(network, lstm_impl, batch, warmup, steps);
    let (min, max) = times
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(a, b), &t| (a.min(t), b.max(t)));
    let step_ms = median(times);
    let backend = if cfg!(feature = "openblas") {
        "burn 0.22.1, ndarray backend with OpenBLAS"
    } else {
        "burn 0.22.1, ndarray backend"
    };
    let layers = match (network, lstm_impl) {
        (Network::Dae, _) => "",
        (Network::Bilstm, LstmImpl::Auto) => ", fused LSTM",
        (Network::Bilstm, LstmImpl::Unfused) => ", per-step LSTM",
    };
    let system = format!("{backend}{layers}");
    Ok(if json {
        serde_json::json!({
            "system": system,
            "model": model,
            "batch": batch,
            "steps": steps,
            "step_ms": (step_ms * 10.0).round() / 10.0,
            "min_ms": (min * 10.0).round() / 10.0,
            "max_ms": (max * 10.0).round() / 10.0,
        })
        .to_string()
    } else {
        format!(
            "{model}, batch {batch}, {system}: median {step_ms:.1} ms per training step \
             over {steps} steps (min {min:.1}, max {max:.1}; {warmup} warm-up steps untimed)"
        )
    })
}
