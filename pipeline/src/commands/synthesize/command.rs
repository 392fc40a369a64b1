//! `gesture synthesize` at the command line: load the build once, synthesize
//! (N times for a benchmark), write the BVH and what else was asked for
//! atomically, and report.

use std::path::PathBuf;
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
}

/// Run `gesture synthesize`: write the BVH (and the preview and TextGrid
/// when asked); the report to print.
pub fn command(r: &Request) -> Result<String, PipelineError> {
    let loading = Instant::now();
    let synthesizer = Synthesizer::load(&r.build)?;
    let load_s = loading.elapsed().as_secs_f64();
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
    let name = r.audio.display().to_string();
    let mut runs = Vec::new();
    let mut last = None;
    for _ in 0..r.repeat {
        let s = synthesizer.synthesize_on_mismatch(&name, &bytes, &r.words, r.on_mismatch)?;
        runs.push(s.total_s);
        last = Some(s);
    }
    let s = last.expect("repeat >= 1");
    runs.sort_by(f64::total_cmp);
    let median = runs[runs.len() / 2];
    write_atomic(&r.output, &s.bytes)?;
    let mut out = format!(
        "{}: {:.2} s of speech -> {} ({} frames at {:.0} fps, model {}{})\n",
        r.audio.display(),
        s.duration_s,
        r.output.display(),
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
    if let Some(p) = &r.textgrid {
        let tg = to_textgrid(&s.alignments, s.duration_s);
        write_atomic(p, textgrid::write_long(&tg).as_bytes())?;
        out += &format!("  alignment -> {}\n", p.display());
    }
    if let Some(p) = &r.preview {
        let bvh = s.bvh.clone().ok_or_else(|| {
            PipelineError::Other(format!(
                "--preview draws BVH motion; for this build's .npz, gesture convert {} to a \
                 BVH with its body model and preview that",
                r.output.display()
            ))
        })?;
        let view = crate::commands::preview::Request {
            motions: vec![(s.model.to_string(), bvh)],
            audio: Some(bytes.clone()),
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
