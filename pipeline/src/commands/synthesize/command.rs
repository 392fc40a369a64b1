//! `gesture synthesize` at the command line: load the build once, pick the
//! model, synthesize (each sample of a generative model; N times for a
//! benchmark), write the BVH and what else was asked for atomically, and
//! report.

use std::path::{Path, PathBuf};
use std::time::Instant;

use gesture_align::textgrids::to_textgrid;
use gesture_formats::textgrid;

use super::{OnMismatch, Synthesizer, Words};
use crate::engine::fsutil::write_atomic;
use crate::error::PipelineError;

/// What `gesture synthesize` was asked for.
pub struct Request {
    pub audio: PathBuf,
    pub words: Words,
    pub build: PathBuf,
    pub output: PathBuf,
    pub preview: Option<PathBuf>,
    pub textgrid: Option<PathBuf>,
    pub repeat: u32,
    /// What a sentence whose words do not fit the audio gets.
    pub on_mismatch: OnMismatch,
    /// The model rendered (a system name); None: the paper's.
    pub model: Option<String>,
    /// Samples of a generative model; more than 1 suffixes the files `_s1`, `_s2`, ...
    pub samples: u64,
    /// Its sampling seed; None: the model's own.
    pub seed: Option<u64>,
}

/// `path` with `_s<k>` before its extension (`out.bvh` -> `out_s2.bvh`).
pub fn sample_path(path: &Path, k: u64) -> PathBuf {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let name = match path.extension() {
        Some(e) => format!("{stem}_s{k}.{}", e.to_string_lossy()),
        None => format!("{stem}_s{k}"),
    };
    path.with_file_name(name)
}

/// Run `gesture synthesize`: write the BVH (and the preview and TextGrid
/// when asked); the report to print.
pub fn command(r: &Request) -> Result<String, PipelineError> {
    let loading = Instant::now();
    let mut synthesizer = Synthesizer::load(&r.build)?;
    if let Some(name) = &r.model {
        synthesizer.choose_model(name)?;
    }
    let load_s = loading.elapsed().as_secs_f64();
    let named = r.model.as_deref().unwrap_or("model");
    if !synthesizer.is_sampled() && (r.samples > 1 || r.seed.is_some()) {
        return Err(PipelineError::Other(format!(
            "--samples / --seed: model {named} is deterministic (one motion per input); a \
             generative model samples (--model flow, trained with `[flow] train = true`)"
        )));
    }
    // An SMPL build writes .npz; a BVH build anything but .npz.
    let form = synthesizer.output_extension();
    let npz_named = r
        .output
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("npz"));
    if npz_named != (form == "npz") {
        return Err(PipelineError::Other(format!(
            "{}: this build renders .{form} motion (its training takes' form); name the output \
             .{form}{}",
            r.output.display(),
            if form == "npz" {
                " (gesture convert makes a BVH of it)"
            } else {
                ""
            }
        )));
    }
    if let (Some(p), "npz") = (&r.preview, form) {
        return Err(PipelineError::Other(format!(
            "--preview draws a BVH build's motion; for this build's .npz, write it and run \
             gesture preview {} --body-model MODEL.npz -o {}",
            r.output.display(),
            p.display()
        )));
    }
    let bytes = std::fs::read(&r.audio).map_err(PipelineError::io(&r.audio))?;
    let mut out = String::new();
    for k in 1..=r.samples {
        let (output, preview) = if r.samples > 1 {
            (
                sample_path(&r.output, k),
                r.preview.as_deref().map(|p| sample_path(p, k)),
            )
        } else {
            (r.output.clone(), r.preview.clone())
        };
        if synthesizer.is_sampled() {
            synthesizer.set_draw(r.seed, k)?;
        }
        let textgrid = if k == 1 { r.textgrid.as_deref() } else { None };
        let files = Files {
            output: &output,
            preview: preview.as_deref(),
            textgrid,
        };
        out += &one(&synthesizer, r, &bytes, &files, load_s)?;
    }
    Ok(out)
}

/// Where one synthesis's files go.
struct Files<'a> {
    output: &'a Path,
    preview: Option<&'a Path>,
    textgrid: Option<&'a Path>,
}

/// One synthesis (`r.repeat` times), its files written; its report.
fn one(
    synthesizer: &Synthesizer,
    r: &Request,
    bytes: &[u8],
    files: &Files<'_>,
    load_s: f64,
) -> Result<String, PipelineError> {
    let name = r.audio.display().to_string();
    let mut runs = Vec::new();
    let mut last = None;
    for _ in 0..r.repeat {
        let s = synthesizer.synthesize_on_mismatch(&name, bytes, &r.words, r.on_mismatch)?;
        runs.push(s.total_s);
        last = Some(s);
    }
    let s = last.expect("repeat >= 1");
    runs.sort_by(f64::total_cmp);
    let median = runs[runs.len() / 2];
    write_atomic(files.output, &s.bytes)?;
    let mut out = format!(
        "{}: {:.2} s of speech -> {} ({} frames at {:.0} fps, model {}{})\n",
        r.audio.display(),
        s.duration_s,
        files.output.display(),
        s.frames,
        s.fps,
        s.model,
        if s.without_words {
            ": no words given, the audio-only model predicts"
        } else {
            ""
        }
    );
    let words: usize = s
        .alignments
        .iter()
        .map(|a| a.words.iter().filter(|w| w.token.is_some()).count())
        .sum();
    if words > 0 {
        out += &format!(
            "  {words} words aligned in {} sentences\n",
            s.alignments.len()
        );
    }
    if let Some(p) = files.textgrid {
        let tg = to_textgrid(&s.alignments, s.duration_s);
        write_atomic(p, textgrid::write_long(&tg).as_bytes())?;
        out += &format!("  alignment -> {}\n", p.display());
    }
    if let Some(p) = files.preview {
        let bvh = s.bvh.clone().ok_or_else(|| {
            PipelineError::Other(format!(
                "--preview draws BVH motion; for this build's .npz, gesture convert {} to a \
                 BVH with its body model and preview that",
                files.output.display()
            ))
        })?;
        let view = crate::commands::preview::Request {
            motions: vec![(s.model.to_string(), bvh)],
            audio: Some(bytes.to_vec()),
            audio_path: Some(r.audio.clone()),
            words: crate::commands::preview::spans_of(&s.alignments),
            ..crate::commands::preview::Request::default()
        };
        out += &format!("  {}\n", crate::commands::preview::write(&view, p)?);
    }
    out += &format!(
        "  time: {median:.3} s{} ({:.0}x real time; {}); the build read in {load_s:.2} s, its models on the first run\n",
        if r.repeat > 1 {
            format!(" (median of {})", r.repeat)
        } else {
            String::new()
        },
        s.duration_s / median.max(1e-9),
        s.timings
            .iter()
            .map(|(k, v)| format!("{k} {v:.3}"))
            .collect::<Vec<_>>()
            .join(", ")
    );
    for w in &s.warnings {
        out += &format!("  warning: {w}\n");
    }
    Ok(out)
}
