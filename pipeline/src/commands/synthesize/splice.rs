//! `gesture synthesize --on-mismatch audio-only`: the stretches of the
//! sentences whose words do not fit the audio (the align stage drops them,
//! and render gives them the mean pose) taken instead from the audio-only
//! model's motion of the same speech, faded in and out over [`FADE_S`].
//!
//! Both motions come from the same build and audio, so they share the
//! skeleton (or body), the rate and the frame count; the blend is per
//! channel: each Euler angle of a BVH along its shorter arc (degrees), an
//! npz's axis-angles and translations linearly. Per channel, not per
//! rotation: near enough for a 0.2 s fade between two poses of the same
//! speaker, not an interpolation of rotations (a joint turned near 180
//! degrees can take a detour mid-fade).

use arrow_array::RecordBatch;
use gesture_core::Severity;
use gesture_formats::bvh::{self, Bvh};
use gesture_formats::{npz, smpl};
use gesture_stages::tables::segment;

use super::build::other;
use super::{MEAN_POSE_NOTE, Synthesis, Synthesizer, Words};
use crate::engine::memory::StageIssue;
use crate::error::PipelineError;
use crate::stages::StageDef;
use crate::stages::align::Align;

/// What synthesis does with a sentence whose words do not fit the audio.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum OnMismatch {
    /// Its frames take the mean pose (the sentence is left out).
    #[default]
    MeanPose,
    /// Its frames are the audio-only model's, from the same speech.
    AudioOnly,
}

impl Synthesizer {
    /// [`Synthesizer::synthesize`], and with [`OnMismatch::AudioOnly`] the
    /// stretches of the sentences left out (their words do not fit) taken
    /// from the audio-only model's motion of the same audio.
    pub fn synthesize_on_mismatch(
        &self,
        audio_name: &str,
        audio_bytes: &[u8],
        words: &Words,
        on_mismatch: OnMismatch,
    ) -> Result<Synthesis, PipelineError> {
        if on_mismatch == OnMismatch::MeanPose {
            return self.synthesize(audio_name, audio_bytes, words);
        }
        if self.audio_only.is_none() {
            return Err(other(format!(
                "--on-mismatch audio-only: {} has no audio-only model: add \"audio_only\" to \
                 [model] ablations and run `gesture run --until model_audio_only --build {}`",
                self.build.display(),
                self.build.display()
            )));
        }
        // Every sentence left out is no error here: the audio-only model
        // then moves through all of them.
        let mut s = self.synthesize_words(audio_name, audio_bytes, words, true)?;
        if s.left_out.is_empty() {
            return Ok(s);
        }
        let alt = self
            .synthesize(audio_name, audio_bytes, &Words::None)
            .map_err(|e| other(format!("--on-mismatch audio-only: {e}")))?;
        let spans: Vec<(f64, f64)> = s.left_out.iter().map(|(_, a, b)| (*a, *b)).collect();
        let w = weights(&spans, s.frames, s.fps);
        let spliced = if s.extension == "bvh" {
            let (b, bytes) = splice_bvh(&s.bytes, &alt.bytes, &w).map_err(other)?;
            s.bvh = Some(b);
            bytes
        } else {
            splice_npz(&s.bytes, &alt.bytes, &w).map_err(other)?
        };
        s.bytes = spliced;
        let note = format!(
            "; its frames are {}'s (--on-mismatch audio-only)",
            alt.model
        );
        // Only the align stage's sentences were replaced (another stage's
        // dropped sentence keeps the mean pose, and says so).
        for x in &mut s.warnings {
            let replaced = s
                .left_out
                .iter()
                .any(|(id, _, _)| x.starts_with(&format!("{id} ({}):", Align::NAME)));
            if replaced {
                *x = x.replace(MEAN_POSE_NOTE, &note);
            }
        }
        s.timings.push(("audio_only", alt.total_s));
        s.total_s += alt.total_s;
        Ok(s)
    }
}

/// (sentence id, start s, end s) of every sentence the align stage left
/// out, from `sentences` (segment's table).
pub fn left_out(
    issues: &[StageIssue],
    sentences: Option<&RecordBatch>,
) -> Result<Vec<(String, f64, f64)>, PipelineError> {
    let dropped: Vec<&str> = issues
        .iter()
        .filter(|i| i.stage == Align::NAME && i.issue.severity == Severity::Dropped)
        .filter_map(|i| i.issue.item.as_deref())
        .collect();
    let (Some(sentences), false) = (sentences, dropped.is_empty()) else {
        return Ok(Vec::new());
    };
    let frames = segment::sentence_frames(sentences).map_err(|e| other(e.to_string()))?;
    Ok(frames
        .into_iter()
        .filter(|f| dropped.contains(&f.sentence_id.as_str()))
        .filter_map(|f| {
            let (first, count) = f.frames?;
            Some((
                f.sentence_id,
                first as f64 / f.fps,
                (first + i64::from(count)) as f64 / f.fps,
            ))
        })
        .collect())
}

/// Seconds over which a replaced stretch fades in, and out.
pub const FADE_S: f64 = 0.2;

/// The audio-only motion's weight at each of `frames` frames at `fps`: 1
/// inside every span (start, end s), rising from 0 over [`FADE_S`] just
/// inside its start and falling back over its last [`FADE_S`] (a shorter
/// span fades over half its length). Spans less than two fades apart are
/// one (no dip to the mean pose between neighbouring sentences).
pub fn weights(spans: &[(f64, f64)], frames: usize, fps: f64) -> Vec<f64> {
    let mut sorted = spans.to_vec();
    sorted.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut merged: Vec<(f64, f64)> = Vec::new();
    for (start, end) in sorted {
        match merged.last_mut() {
            Some(last) if start - last.1 < 2.0 * FADE_S => last.1 = last.1.max(end),
            _ => merged.push((start, end)),
        }
    }
    let mut w = vec![0.0f64; frames];
    for (start, end) in merged {
        let fade = FADE_S.min((end - start) / 2.0).max(1e-9);
        for (i, x) in w.iter_mut().enumerate() {
            let t = i as f64 / fps;
            if t >= start && t < end {
                let edge = ((t - start).min(end - t) / fade).min(1.0);
                *x = x.max(edge);
            }
        }
    }
    w
}

/// `main` with `alt`'s frames blended in at `w`: the two BVH files' bytes
/// (the same skeleton and frame count), the blended file and its bytes.
pub fn splice_bvh(main: &[u8], alt: &[u8], w: &[f64]) -> Result<(Bvh, Vec<u8>), String> {
    let parse = |b: &[u8]| bvh::parse(&String::from_utf8_lossy(b)).map_err(|e| e.to_string());
    let (mut out, alt) = (parse(main)?, parse(alt)?);
    let width = out.channels_per_frame();
    if alt.channels_per_frame() != width || alt.num_frames() != out.num_frames() {
        return Err(format!(
            "the audio-only motion has {} frames of {} channels, the words' {} of {width}",
            alt.num_frames(),
            alt.channels_per_frame(),
            out.num_frames()
        ));
    }
    let rotation: Vec<bool> = {
        let mut r = vec![false; width];
        for j in &out.joints {
            for (k, c) in j.channels.iter().enumerate() {
                r[j.first_channel + k] = c.is_rotation();
            }
        }
        r
    };
    for (f, &a) in w.iter().enumerate().take(out.num_frames()) {
        if a <= 0.0 {
            continue;
        }
        let row = &mut out.motion[f * width..(f + 1) * width];
        let other = &alt.motion[f * width..(f + 1) * width];
        for ((x, &y), &angle) in row.iter_mut().zip(other).zip(&rotation) {
            let d = if angle {
                (y - *x + 180.0).rem_euclid(360.0) - 180.0
            } else {
                y - *x
            };
            *x += (a as f32) * d;
        }
    }
    let bytes = bvh::write(&out).into_bytes();
    Ok((out, bytes))
}

/// As [`splice_bvh`] for two SMPL-X / SMPL-H `.npz` files (the first's
/// keys written back).
pub fn splice_npz(main: &[u8], alt: &[u8], w: &[f64]) -> Result<Vec<u8>, String> {
    let parse = |b: &[u8]| {
        npz::read(b)
            .and_then(smpl::parse_motion)
            .map_err(|e| e.to_string())
    };
    let (m, a) = (parse(main)?, parse(alt)?);
    if m.frames != a.frames || m.poses.len() != a.poses.len() {
        return Err(format!(
            "the audio-only motion has {} frames of {} pose values, the words' {} of {}",
            a.frames,
            a.poses.len() / a.frames.max(1),
            m.frames,
            m.poses.len() / m.frames.max(1)
        ));
    }
    let blend = |x: &[f64], y: &[f64]| -> Vec<f64> {
        let per = x.len() / m.frames.max(1);
        x.iter()
            .zip(y)
            .enumerate()
            .map(|(i, (x, y))| x + w.get(i / per.max(1)).copied().unwrap_or(0.0) * (y - x))
            .collect()
    };
    let (poses, trans) = (blend(&m.poses, &a.poses), blend(&m.trans, &a.trans));
    let out = smpl::motion_npz(Some(&m), m.body, m.frames, m.fps, poses, trans)
        .map_err(|e| e.to_string())?;
    npz::write(&out).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stretches_fade_in_and_out_inside_their_span() {
        // 10 fps: a 1 s span from 0.5 s, faded over 0.2 s each end.
        let w = weights(&[(0.5, 1.5)], 20, 10.0);
        let expect = [
            0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.5, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, 0.5, 0.0, 0.0,
        ];
        for (i, e) in expect.iter().enumerate() {
            assert!((w[i] - e).abs() < 1e-9, "frame {i}: {} against {e}", w[i]);
        }
        // A short span fades over half its length.
        let w = weights(&[(0.0, 0.2)], 4, 10.0);
        assert!((w[0] - 0.0).abs() < 1e-9 && (w[1] - 1.0).abs() < 1e-9 && w[2] == 0.0);
        // Neighbours 0.3 s apart are one span: no dip between them.
        let w = weights(&[(1.3, 2.0), (0.0, 1.0)], 20, 10.0);
        assert!(w[2..19].iter().all(|&x| (x - 1.0).abs() < 1e-9), "{w:?}");
        assert!((w[19] - 0.5).abs() < 1e-9, "{w:?}");
    }

    #[test]
    fn rotations_blend_along_the_shorter_arc() {
        let file = |z: f32| {
            format!(
                "HIERARCHY\nROOT Hips\n{{\n  OFFSET 0 0 0\n  CHANNELS 4 Xposition Zrotation \
                 Xrotation Yrotation\n  End Site\n  {{\n    OFFSET 0 1 0\n  }}\n}}\nMOTION\n\
                 Frames: 2\nFrame Time: 0.5\n0 {z} 0 0\n1 {z} 0 0\n"
            )
        };
        let (b, _) =
            splice_bvh(file(170.0).as_bytes(), file(-170.0).as_bytes(), &[0.0, 0.5]).unwrap();
        assert_eq!(b.frame(0), &[0.0, 170.0, 0.0, 0.0]);
        // Halfway from 170 to -170 degrees through 180, not through 0.
        assert!(
            (b.frame(1)[1].rem_euclid(360.0) - 180.0).abs() < 1e-4,
            "{:?}",
            b.frame(1)
        );
        assert_eq!(b.frame(1)[0], 1.0);
        let e = splice_bvh(file(0.0).as_bytes(), b"HIERARCHY\n", &[0.0]).unwrap_err();
        assert!(!e.is_empty());
    }
}
