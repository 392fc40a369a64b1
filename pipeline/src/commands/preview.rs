//! `gesture preview` and the previews other commands write: BVH files (or
//! SMPL-X / SMPL-H `.npz` with their body model) to a
//! GIF, a PNG contact sheet, or (when ffmpeg is installed) an MP4 with the
//! sound. The drawing is `gesture_eval::preview`'s; this module reads the
//! files, picks the encoder by extension and writes atomically.

use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use gesture_align::SentenceAlignment;
use gesture_eval::preview::{self, Loudness, Motion, PreviewParams, Scene, WordSpan};
use gesture_formats::bvh::Bvh;
use gesture_formats::smpl::BodyModel;
use gesture_formats::{transcript, wav};
use gesture_motion::source::SourceMotion;

use crate::engine::fsutil::write_atomic;
use crate::error::PipelineError;

/// What to preview.
#[derive(Default)]
pub struct Request {
    /// (label, motion), drawn side by side in this order.
    pub motions: Vec<(String, Bvh)>,
    /// WAV bytes: the loudness on the timeline, and the MP4's sound.
    pub audio: Option<Vec<u8>>,
    /// The WAV file, for ffmpeg.
    pub audio_path: Option<PathBuf>,
    pub words: Vec<WordSpan>,
    pub params: PreviewParams,
}

fn other(m: impl Into<String>) -> PipelineError {
    PipelineError::Other(m.into())
}

/// A BVH file, or an SMPL-X / SMPL-H `.npz` on its body's skeleton from
/// `body` (see `SourceMotion::skeleton`), labelled by its stem.
pub fn read_bvh(path: &Path, body: Option<&BodyModel>) -> Result<(String, Bvh), PipelineError> {
    let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
    let name = path.display().to_string();
    let m = SourceMotion::parse(&name, &bytes).map_err(|e| other(e.to_string()))?;
    if matches!(m, SourceMotion::Smpl(_)) && body.is_none() {
        return Err(other(format!(
            "{name}: drawing SMPL-X / SMPL-H motion needs its body model: pass --body-model \
             (the smplx package's .npz; licence-gated, not shipped)"
        )));
    }
    let b = m
        .skeleton(body)
        .map_err(|e| other(e.in_file(&name).to_string()))?;
    let name = path
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("motion")
        .to_string();
    Ok((name, b))
}

/// Motion files ([`read_bvh`]) labelled by `labels` (in order), else by
/// their stems, with the parent folder's name in front when two stems are
/// the same.
pub fn read_labelled(
    files: &[PathBuf],
    labels: &[String],
    body: Option<&BodyModel>,
) -> Result<Vec<(String, Bvh)>, PipelineError> {
    if !labels.is_empty() && labels.len() != files.len() {
        return Err(other(format!(
            "--labels names {} figures, there are {} BVH files",
            labels.len(),
            files.len()
        )));
    }
    let mut out = files
        .iter()
        .map(|f| read_bvh(f, body))
        .collect::<Result<Vec<_>, _>>()?;
    let stems: Vec<String> = out.iter().map(|(n, _)| n.clone()).collect();
    for (i, (name, _)) in out.iter_mut().enumerate() {
        if let Some(l) = labels.get(i) {
            *name = l.clone();
        } else if stems.iter().filter(|s| **s == stems[i]).count() > 1
            && let Some(parent) = files[i]
                .parent()
                .and_then(|p| p.file_name())
                .and_then(|p| p.to_str())
        {
            *name = format!("{parent}/{}", stems[i]);
        }
    }
    Ok(out)
}

/// The timed words of a transcript or TextGrid file (untimed words left out).
pub fn read_words(path: &Path) -> Result<Vec<WordSpan>, PipelineError> {
    let bytes = std::fs::read(path).map_err(PipelineError::io(path))?;
    let name = path.display().to_string();
    let t = transcript::parse(&name, &bytes).map_err(|e| other(e.in_file(&name).to_string()))?;
    Ok(t.words()
        .filter_map(|w| {
            Some(WordSpan {
                label: w.word.clone(),
                start_s: w.start_s?,
                end_s: w.end_s?,
            })
        })
        .collect())
}

/// The aligned words of `alignments`, silences left out.
pub fn spans_of(alignments: &[SentenceAlignment]) -> Vec<WordSpan> {
    alignments
        .iter()
        .flat_map(|a| a.words.iter())
        .filter(|w| !gesture_align::is_silence_label(&w.label))
        .map(|w| WordSpan {
            label: w.label.clone(),
            start_s: w.start_s,
            end_s: w.end_s,
        })
        .collect()
}

/// Write the preview of `r` to `out` (.gif, .png or .mp4); what was written.
pub fn write(r: &Request, out: &Path) -> Result<String, PipelineError> {
    let samples = r
        .audio
        .as_deref()
        .map(|bytes| {
            let name = r
                .audio_path
                .as_ref()
                .map_or("audio".to_string(), |p| p.display().to_string());
            wav::read_mono(bytes).map_err(|e| other(e.in_file(&name).to_string()))
        })
        .transpose()?;
    let scene = Scene {
        motions: r
            .motions
            .iter()
            .map(|(name, bvh)| Motion { name, bvh })
            .collect(),
        words: &r.words,
        loudness: samples.as_ref().map(|(s, rate)| Loudness::of(s, *rate)),
    };
    let ext = out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    let in_out = |e: gesture_core::InputError| other(format!("{}: {e}", out.display()));
    match ext.as_deref() {
        Some("gif") => {
            let (bytes, frames) = preview::gif(&scene, &r.params).map_err(in_out)?;
            write_atomic(out, &bytes)?;
            Ok(format!(
                "preview -> {} ({frames} frames at {} fps, {} KB)",
                out.display(),
                r.params.fps,
                bytes.len() / 1024
            ))
        }
        Some("png") => {
            let bytes = preview::contact_sheet(&scene, &r.params).map_err(in_out)?;
            write_atomic(out, &bytes)?;
            Ok(format!(
                "preview -> {} ({} frames, one under the other)",
                out.display(),
                r.params.sheet_frames
            ))
        }
        Some("mp4") => mp4(&scene, r, out),
        _ => Err(other(format!(
            "{}: a preview is .gif, .png or .mp4 (with ffmpeg)",
            out.display()
        ))),
    }
}

/// Whether `ffmpeg` runs.
pub fn has_ffmpeg() -> bool {
    Command::new("ffmpeg")
        .arg("-version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success())
}

/// The frames piped to ffmpeg as raw RGB, with the audio when given.
fn mp4(scene: &Scene<'_>, r: &Request, out: &Path) -> Result<String, PipelineError> {
    if !has_ffmpeg() {
        return Err(other(format!(
            "{}: MP4 needs ffmpeg, which is not on PATH (Debian: apt install ffmpeg); write .gif or .png instead",
            out.display()
        )));
    }
    let tmp = out.with_extension("partial.mp4");
    let mut child: Option<std::process::Child> = None;
    let fps = r.params.fps.to_string();
    let frames = preview::frames(scene, &r.params, &mut |rgb, (w, h)| {
        if child.is_none() {
            let mut cmd = Command::new("ffmpeg");
            cmd.args([
                "-loglevel",
                "error",
                "-y",
                "-f",
                "rawvideo",
                "-pix_fmt",
                "rgb24",
            ])
            .args(["-s", &format!("{w}x{h}"), "-r", &fps, "-i", "-"]);
            if let Some(a) = &r.audio_path {
                cmd.args(["-ss", &r.params.start_s.to_string(), "-i"])
                    .arg(a);
                cmd.args(["-c:a", "aac", "-shortest"]);
            }
            cmd.args([
                "-c:v",
                "libx264",
                "-pix_fmt",
                "yuv420p",
                "-vf",
                "pad=ceil(iw/2)*2:ceil(ih/2)*2",
            ])
            .arg(&tmp)
            .stdin(Stdio::piped());
            child = Some(
                cmd.spawn()
                    .map_err(|e| format!("cannot start ffmpeg: {e}"))?,
            );
        }
        let stdin = child.as_mut().and_then(|c| c.stdin.as_mut());
        stdin
            .ok_or("ffmpeg closed its input")?
            .write_all(rgb)
            .map_err(|e| format!("ffmpeg: {e}"))
    })
    .map_err(|e| other(format!("{}: {e}", out.display())))?;
    let status = child
        .map(|mut c| {
            drop(c.stdin.take());
            c.wait()
        })
        .transpose()
        .map_err(PipelineError::io(&tmp))?;
    if !status.is_some_and(|s| s.success()) {
        let _ = std::fs::remove_file(&tmp);
        return Err(other(format!("{}: ffmpeg failed", out.display())));
    }
    std::fs::rename(&tmp, out).map_err(PipelineError::io(out))?;
    Ok(format!(
        "preview -> {} ({frames} frames at {} fps{})",
        out.display(),
        r.params.fps,
        if r.audio_path.is_some() {
            ", with the sound"
        } else {
            ""
        }
    ))
}
