//! `gesture synthesize`: new speech (a WAV file and, when known, its words)
//! to a BVH with a trained build, in memory: the registry's stages from the
//! corpus files to `render` (ingest, segment, lexicon, align, audio and
//! word features, text features, predict, render), the very stage
//! definitions `gesture run` runs, each bound to the params that stage of
//! the build ran with (its manifest), on the audio and words held in memory
//! as a one-recording corpus ([`crate::engine::memory`]). The fitted stages
//! (the acoustic model, the embedder, the DAE, the models, the statistics)
//! are read from the build.
//!
//! Words: a transcript file (any form ingest reads), a plain text, or none.
//! What synthesis does in front of the stages is only for speech that is
//! not a corpus recording: untimed words are first aligned as one utterance
//! over the whole audio, and ingest's table is made from them with the times
//! found (the function the ingest stage calls); without words, segment's
//! table is one sentence over the audio and align's one silence over it,
//! and the audio-only model is rendered.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use arrow_array::RecordBatch;
use gesture_align::model::AcousticModel;
use gesture_align::{AlignParams, Aligned, SentenceAlignment};
use gesture_core::{InputError, Severity, ShardOutput};
use gesture_formats::bvh::{self, Bvh};
use gesture_formats::transcript::{self, Transcript};
use gesture_formats::wav;
use gesture_formats::{npz, smpl};
use gesture_lexicon::Lexicon;
use gesture_signal::audio::AudioParams;
use gesture_stages::tables::ingest::{IngestParams, RecordingSource, SourceFile, ingest_parsed};
use gesture_stages::tables::lexicon_table::{Pronouncer, words_table};
use gesture_stages::tables::segment::{self, SegmentParams, SentenceWords};

use crate::engine::hashes::blake3_hex;
use crate::engine::memory::{self, InMemory};
use crate::error::PipelineError;
use crate::stages::align::Align;
use crate::stages::ingest::Ingest;
use crate::stages::models::{RENDERED, models};
use crate::stages::render::Render;
use crate::stages::segment::Segment;
use crate::stages::{Stage, StageDef};

mod build;
mod choice;
mod command;
mod load;
mod splice;

use build::other;
pub use command::{Request, command};
pub use splice::OnMismatch;

/// How a warning ends for a sentence left out (render gives it the mean pose).
const MEAN_POSE_NOTE: &str = "; its frames take the mean pose";

/// Where the build's render skeleton `name` lies in the in-memory corpus
/// (render's `[render] reference` in synthesis; outside the top level, so
/// ingest does not take it for a recording's motion).
fn in_memory(name: &str) -> String {
    format!("render/{name}")
}

/// The words that go with the audio.
pub enum Words {
    /// A transcript file: Google STT JSON, TextGrid, TSV, plain text, ...
    Transcript(PathBuf),
    /// A plain text (no times).
    Text(String),
    /// No words: the audio-only model.
    None,
}

/// A build loaded for synthesis, once.
pub struct Synthesizer {
    build: PathBuf,
    ingest: IngestParams,
    segment: SegmentParams,
    audio: AudioParams,
    align: AlignParams,
    lexicon: Lexicon,
    acoustic: AcousticModel,
    /// The build's `render/bvh/_skeleton.bvh` (an SMPL build's
    /// `_reference.npz`): its in-memory path and bytes.
    skeleton: (String, Vec<u8>),
    /// The registry's stages from the corpus files to render, in graph
    /// order, bound to the build's params (they hold the models once loaded).
    stages: Vec<Box<dyn Stage>>,
    /// The model for speech without words and render bound to render it.
    audio_only: Option<(&'static str, Box<dyn Stage>)>,
    /// The model `--model` picked, when not the paper's.
    chosen: Option<choice::Chosen>,
}

/// One synthesis: the motion and what was done to make it.
pub struct Synthesis {
    /// The motion as a BVH (a BVH build's; None for an SMPL build's npz).
    pub bvh: Option<Bvh>,
    /// The motion file's bytes, as render made them: a BVH, or for an SMPL
    /// build an `.npz` in the training takes' form.
    pub bytes: Vec<u8>,
    /// `bvh` or `npz`.
    pub extension: &'static str,
    pub frames: usize,
    pub fps: f64,
    /// The model that predicted (`model`, or without words `model_audio_only`).
    pub model: &'static str,
    /// No words were given: a model of the audio alone predicted.
    pub without_words: bool,
    /// The words and phones as aligned (none without words).
    pub alignments: Vec<SentenceAlignment>,
    pub duration_s: f64,
    /// Things the user should know (sentences left to the mean pose, and why).
    pub warnings: Vec<String>,
    /// (sentence id, start s, end s) of the sentences the align stage left
    /// out (their words do not fit the audio).
    pub left_out: Vec<(String, f64, f64)>,
    /// Wall-clock seconds by phase (synthesis's own, then each stage), in order.
    pub timings: Vec<(&'static str, f64)>,
    /// Wall-clock seconds of the whole synthesis.
    pub total_s: f64,
}

impl Synthesizer {
    /// The extension of the motion this build renders: `npz` for an SMPL
    /// build (its render reference is an npz), else `bvh`.
    pub fn output_extension(&self) -> &'static str {
        if gesture_motion::source::is_npz(&self.skeleton.0) {
            "npz"
        } else {
            "bvh"
        }
    }

    /// Motion for `audio` (WAV bytes; file name `audio_name`) and its `words`.
    pub fn synthesize(
        &self,
        audio_name: &str,
        audio_bytes: &[u8],
        words: &Words,
    ) -> Result<Synthesis, PipelineError> {
        self.synthesize_words(audio_name, audio_bytes, words, false)
    }

    /// [`Self::synthesize`]; with `none_aligned_ok` a transcript none of
    /// whose sentences aligns is no error (every sentence is left out).
    fn synthesize_words(
        &self,
        audio_name: &str,
        audio_bytes: &[u8],
        words: &Words,
        none_aligned_ok: bool,
    ) -> Result<Synthesis, PipelineError> {
        let started = Instant::now();
        let mut timings = Vec::new();
        let mut t = Instant::now();
        let audio_err = |e: InputError| other(e.in_file(audio_name).to_string());
        let (samples, rate) = wav::read_mono(audio_bytes).map_err(audio_err)?;
        let duration_s = samples.len() as f64 / f64::from(rate.max(1));
        check_audible(&samples, duration_s, self.audio.silence_rms).map_err(audio_err)?;
        let id = Path::new(audio_name)
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("audio")
            .to_string();
        let audio_file = format!("{id}.wav");
        let mut corpus = BTreeMap::from([
            (audio_file.clone(), audio_bytes.to_vec()),
            self.skeleton.clone(),
        ]);
        let (transcript_name, transcript) = match words {
            Words::Transcript(p) => {
                let bytes = std::fs::read(p).map_err(PipelineError::io(p))?;
                let name = p.display().to_string();
                let t = transcript::parse(&name, &bytes)
                    .map_err(|e| other(e.in_file(&name).to_string()))?;
                let ext = name.rsplit_once('.').map_or("", |(_, e)| e);
                corpus.insert(format!("{id}.{}", ext.to_ascii_lowercase()), bytes);
                (name, Some(t))
            }
            Words::Text(text) => {
                let t = transcript::parse("text.txt", text.as_bytes())
                    .map_err(|e| other(format!("--text: {e}")))?;
                ("--text".to_string(), Some(t))
            }
            Words::None => (String::new(), None),
        };
        if let Some(t) = &transcript
            && t.words().next().is_none()
        {
            return Err(other(format!(
                "{transcript_name}: no words; leave out --transcript and --text to synthesize from the audio alone"
            )));
        }
        timings.push(("read", t.elapsed().as_secs_f64()));
        // The chosen model, unless it needs words that are not there.
        let chosen = self
            .chosen
            .as_ref()
            .filter(|c| transcript.is_some() || c.audio_only);
        let (model, render) = match (&transcript, chosen, &self.audio_only) {
            (_, Some(c), _) => (c.system, c.render.as_ref()),
            (Some(_), None, _) => (RENDERED.system, self.stage(Render::NAME)),
            (None, None, Some((system, render))) => (*system, render.as_ref()),
            (None, None, None) => {
                return Err(other(format!(
                    "{}: without words synthesis needs the audio-only model, which this build has not \
                     trained: add \"audio_only\" to [model] ablations and run `gesture run --until \
                     model_audio_only --build {}`",
                    self.build.display(),
                    self.build.display()
                )));
            }
        };
        let mut memory = InMemory::new(corpus);
        // Predict with the model rendered only (and the paper's, which predict requires).
        for m in models() {
            if m.system != model && m.system != RENDERED.system {
                memory.hide(m.stage.name);
            }
        }
        let mut stages: Vec<&dyn Stage> = self.stages.iter().map(|s| s.as_ref()).collect();
        *stages.last_mut().expect("render is last") = render;
        t = Instant::now();
        match &transcript {
            Some(untimed) if untimed.words().all(|w| w.start_s.is_none()) => {
                let timed = self.time_words(&id, untimed.clone(), &samples, rate)?;
                timings.push(("align_untimed", t.elapsed().as_secs_f64()));
                // Ingest's table, as the stage makes it, with the words timed.
                let blake3 = blake3_hex(audio_bytes);
                let src = RecordingSource {
                    id: &id,
                    subset: None,
                    listed_split: None,
                    audio: SourceFile {
                        path: &audio_file,
                        bytes: audio_bytes,
                        blake3: &blake3,
                    },
                    motion: None,
                    transcript: Some(SourceFile {
                        path: &transcript_name,
                        bytes: &[],
                        blake3: "",
                    }),
                };
                let out = ingest_parsed(&src, Some(&timed), &self.ingest)
                    .map_err(|e| other(e.to_string()))?;
                memory.supply(self.stage(Ingest::NAME), vec![(id.clone(), out)]);
            }
            Some(_) => {}
            None => self.supply_unworded(&id, &mut memory)?,
        }
        let ran = memory::run(&stages, &self.build, &mut memory)?;
        timings.extend(ran.seconds);
        let warnings: Vec<String> = ran.issues.iter().map(warning).collect();
        let left_out = splice::left_out(&ran.issues, memory.table(Segment::NAME, &id))?;
        let alignments = match memory.table(Align::NAME, &id) {
            Some(b) if transcript.is_some() => gesture_align::from_table(b)
                .map_err(|e| other(e.to_string()))?
                .into_iter()
                .collect(),
            _ => Vec::new(),
        };
        if transcript.is_some() && alignments.is_empty() && !none_aligned_ok {
            return Err(other(format!(
                "{audio_name}: no sentence of {transcript_name} could be aligned: {}",
                warnings.join("; ")
            )));
        }
        let files = memory.artifact(Render::NAME).map(|a| &a.files);
        let found = ["bvh", "npz"].into_iter().find_map(|ext| {
            files
                .and_then(|f| f.get(&format!("{id}.{ext}")))
                .map(|b| (ext, b.clone()))
        });
        let (extension, bytes) =
            found.ok_or_else(|| other(format!("internal: render made no {id}.bvh or .npz")))?;
        let (bvh, frames, fps) = if extension == "bvh" {
            let b =
                bvh::parse(&String::from_utf8_lossy(&bytes)).map_err(|e| other(e.to_string()))?;
            let (n, f) = (b.num_frames(), b.fps());
            (Some(b), n, f)
        } else {
            let m = npz::read(&bytes)
                .and_then(smpl::parse_motion)
                .map_err(|e| other(e.to_string()))?;
            (None, m.frames, m.fps)
        };
        Ok(Synthesis {
            bvh,
            bytes,
            extension,
            frames,
            fps,
            model,
            without_words: transcript.is_none(),
            alignments,
            duration_s,
            warnings,
            left_out,
            timings,
            total_s: started.elapsed().as_secs_f64(),
        })
    }

    /// Stage `name` of the subgraph.
    fn stage(&self, name: &str) -> &dyn Stage {
        self.stages
            .iter()
            .find(|s| s.name() == name)
            .map(|s| s.as_ref())
            .expect("a stage of the synthesis subgraph")
    }

    /// Without words: ingest's table by its stage, then segment's (one
    /// sentence over the audio) and align's (one silence over it) supplied.
    fn supply_unworded(&self, id: &str, memory: &mut InMemory) -> Result<(), PipelineError> {
        let ingest = self.stage(Ingest::NAME);
        memory::run(&[ingest], &self.build, memory)?;
        let recordings = memory
            .table(Ingest::NAME, id)
            .ok_or_else(|| other(format!("internal: ingest made no {id}")))?;
        let sentences =
            segment::unworded(recordings, &self.segment).map_err(|e| other(e.to_string()))?;
        let alignments = silent_alignments(&sentences.batch)?;
        let table = gesture_align::table(id, &alignments).map_err(|e| other(e.to_string()))?;
        memory.supply(self.stage(Segment::NAME), vec![(id.to_string(), sentences)]);
        let aligned = ShardOutput::new(table, Vec::new(), BTreeMap::new());
        memory.supply(self.stage(Align::NAME), vec![(id.to_string(), aligned)]);
        Ok(())
    }

    /// `t` with times from one alignment of all its words over the whole audio.
    fn time_words(
        &self,
        id: &str,
        mut t: Transcript,
        samples: &[f32],
        rate: u32,
    ) -> Result<Transcript, PipelineError> {
        let tokens: Vec<String> = t.words().map(|w| w.word.clone()).collect();
        let lex = words_table(&tokens, &self.lexicon).map_err(|e| other(e.to_string()))?;
        let pron = Pronouncer::from_table(&lex.batch).map_err(|e| other(e.to_string()))?;
        let rows = [SentenceWords {
            sentence_id: format!("{id}_all"),
            span: None,
            words: t.words().map(|w| w.word.clone()).collect(),
        }];
        let input = gesture_align::recording_input(id, &rows, samples, rate, &pron, &self.align)
            .map_err(|e| other(e.to_string()))?;
        if input.sentences.is_empty() {
            return Err(other(format!(
                "the words cannot be aligned: {}",
                input
                    .issues
                    .iter()
                    .map(|i| i.error.to_string())
                    .collect::<Vec<_>>()
                    .join("; ")
            )));
        }
        // This pass only places the sentence breaks (at the pauses), which
        // one round of adaptation does as well as four (data/unseen's final
        // phone MAE, 15.7 ms, either way) at a third of the time; each
        // sentence is then aligned, fully adapted, in its own window.
        let breaks = AlignParams {
            adapt_passes: self.align.adapt_passes.min(1),
            mean_adapt_passes: 0,
            ..self.align.clone()
        };
        let a = gesture_align::align_recording(&input, &self.acoustic, &breaks)
            .remove(0)
            .map_err(other)?;
        let mut times: BTreeMap<i32, (f64, f64)> = BTreeMap::new();
        for w in a
            .words
            .iter()
            .filter(|w| !gesture_align::is_silence_label(&w.label))
        {
            if let Some(k) = w.token {
                let e = times.entry(k).or_insert((w.start_s, w.end_s));
                e.0 = e.0.min(w.start_s);
                e.1 = e.1.max(w.end_s);
            }
        }
        let mut k = 0;
        for seg in &mut t.segments {
            for w in &mut seg.words {
                if let Some(&(a, b)) = times.get(&k) {
                    w.start_s = Some(a);
                    w.end_s = Some(b);
                }
                k += 1;
            }
        }
        Ok(t)
    }
}

/// A shard's issue as the user reads it: the sentence (or stage) and why.
fn warning(i: &memory::StageIssue) -> String {
    let what = i.issue.item.as_deref().unwrap_or(&i.shard);
    let left_out = match i.issue.severity {
        Severity::Dropped => MEAN_POSE_NOTE,
        _ => "",
    };
    format!("{what} ({}): {}{left_out}", i.stage, i.issue.error)
}

/// An error for audio there is nothing to gesture to.
fn check_audible(samples: &[f32], duration_s: f64, silence_rms: f64) -> Result<(), InputError> {
    if duration_s < 0.1 {
        return Err(InputError::new(format!(
            "the audio lasts {duration_s:.3} s; synthesis needs at least 0.1 s"
        )));
    }
    let rms = (samples
        .iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        / samples.len() as f64)
        .sqrt();
    if rms < silence_rms {
        return Err(InputError::new(format!(
            "the audio is silent (RMS {rms:.2e}, below audio_features.silence_rms = {silence_rms}); \
             nothing to gesture to"
        )));
    }
    Ok(())
}

/// One silence phone over each sentence: the alignments of sentences without words.
fn silent_alignments(sentences: &RecordBatch) -> Result<Vec<SentenceAlignment>, PipelineError> {
    let frames = segment::sentence_frames(sentences).map_err(|e| other(e.to_string()))?;
    Ok(frames
        .iter()
        .filter_map(|s| {
            let (first, count) = s.frames?;
            let (start_s, end_s) = (
                first as f64 / s.fps,
                (first + i64::from(count)) as f64 / s.fps,
            );
            Some(SentenceAlignment {
                sentence_id: s.sentence_id.clone(),
                words: Vec::new(),
                phones: vec![Aligned {
                    label: "sil".into(),
                    start_s,
                    end_s,
                    word_index: None,
                    token: None,
                    stress: None,
                }],
                transcript_cost: 0.0,
                untranscribed_s: 0.0,
                speech_in_silence_s: 0.0,
                heard_speech_s: 0.0,
                shuffled_cost: None,
            })
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn silence_and_empty_audio_are_refused_with_the_reason() {
        let e = check_audible(&[0.0; 16_000], 1.0, 0.001).unwrap_err();
        assert!(e.to_string().contains("silent"), "{e}");
        let e = check_audible(&[0.5; 10], 0.000_6, 0.001).unwrap_err();
        assert!(e.to_string().contains("0.1 s"), "{e}");
        let tone: Vec<f32> = (0..16_000).map(|i| (i as f32 * 0.1).sin() * 0.1).collect();
        assert!(check_audible(&tone, 1.0, 0.001).is_ok());
    }
}
