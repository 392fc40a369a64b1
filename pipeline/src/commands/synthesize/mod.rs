//! `gesture synthesize`: new speech (a WAV file and, when known, its words)
//! to a BVH with a trained build's artifacts, in memory: the same stage
//! functions as `gesture run` (ingest, segment, align, audio and text
//! features, predict, render), with the params each stage of that build ran
//! with, read from its manifests.
//!
//! Words: a transcript file (any form ingest reads), a plain text, or none.
//! Untimed words are first aligned as one utterance over the whole audio;
//! their times then split them into sentences as a timed transcript's are.
//! Without words the audio-only ablation predicts, over one sentence that
//! spans the audio.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use arrow_array::RecordBatch;
use gesture_align::model::AcousticModel;
use gesture_align::{AlignParams, Aligned, SentenceAlignment};
use gesture_core::InputError;
use gesture_embed::Embedder;
use gesture_formats::bvh::Bvh;
use gesture_formats::transcript::{self, Transcript};
use gesture_formats::wav;
use gesture_lexicon::Lexicon;
use gesture_nn::dae::model::DaeModel;
use gesture_nn::gesture::predict::{
    CodePredictor, Predictor, SmoothingParams, model_sentences, predictions_table,
};
use gesture_signal::audio::AudioParams;
use gesture_stages::tables::audio_features::audio_table;
use gesture_stages::tables::ingest::{IngestParams, RecordingSource, SourceFile, ingest_parsed};
use gesture_stages::tables::lexicon_table::{Pronouncer, words_table};
use gesture_stages::tables::segment::{self, SegmentParams, SentenceWords, sentence_words};
use gesture_stages::tables::text_features::{TextFeaturesParams, text_features};
use gesture_stages::tables::word_embeddings::word_embeddings;
use gesture_text::questions::QuestionSet;
use gesture_text::vector::Vectoriser;

use crate::engine::hashes::blake3_hex;
use crate::error::PipelineError;
use crate::stages::render::{PosedSkeleton, RenderStageParams, render_sentences};

mod build;
mod command;
mod load;

use build::other;
pub use command::{Request, command};

/// The words that go with the audio.
pub enum Words {
    /// A transcript file: Google STT JSON, TextGrid, TSV, plain text, ...
    Transcript(PathBuf),
    /// A plain text (no times).
    Text(String),
    /// No words: the audio-only model.
    None,
}

/// A fitted gesture model and the vectoriser of its inputs.
struct Fitted {
    name: &'static str,
    model: std::sync::Arc<dyn CodePredictor>,
    vectoriser: Vectoriser,
}

/// Everything a build fitted that synthesis needs, loaded once.
pub struct Synthesizer {
    build: PathBuf,
    ingest: IngestParams,
    segment: SegmentParams,
    audio: AudioParams,
    align: AlignParams,
    text: TextFeaturesParams,
    smoothing: SmoothingParams,
    render: RenderStageParams,
    lexicon: Lexicon,
    acoustic: AcousticModel,
    embedder: Embedder,
    dae: DaeModel,
    full: Fitted,
    audio_only: Option<Fitted>,
    posed: PosedSkeleton,
}

/// One synthesis: the motion and what was done to make it.
pub struct Synthesis {
    pub bvh: Bvh,
    /// The model that predicted (`model`, or without words `model_audio_only`).
    pub model: &'static str,
    /// No words were given: a model of the audio alone predicted.
    pub without_words: bool,
    /// The words and phones as aligned (none without words).
    pub alignments: Vec<SentenceAlignment>,
    pub duration_s: f64,
    /// Things the user should know (poor transcript fit, sentences left to the mean pose).
    pub warnings: Vec<String>,
    /// Wall-clock seconds by phase, in order.
    pub timings: Vec<(&'static str, f64)>,
    /// Wall-clock seconds of the whole synthesis.
    pub total_s: f64,
}

impl Synthesizer {
    /// Motion for `audio` (WAV bytes; file name `audio_name`) and its `words`.
    pub fn synthesize(
        &self,
        audio_name: &str,
        audio_bytes: &[u8],
        words: &Words,
    ) -> Result<Synthesis, PipelineError> {
        let started = Instant::now();
        let mut timings = Vec::new();
        let mut lap = |name: &'static str, t: &mut Instant| {
            timings.push((name, t.elapsed().as_secs_f64()));
            *t = Instant::now();
        };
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
        let (transcript_name, transcript) = match words {
            Words::Transcript(p) => {
                let bytes = std::fs::read(p).map_err(PipelineError::io(p))?;
                let name = p.display().to_string();
                let t = transcript::parse(&name, &bytes)
                    .map_err(|e| other(e.in_file(&name).to_string()))?;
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
        let pron = match &transcript {
            Some(t) => {
                let tokens: Vec<String> = t.words().map(|w| w.word.clone()).collect();
                let lex = words_table(&tokens, &self.lexicon)
                    .map_err(|e| other(e.in_file(&transcript_name).to_string()))?;
                Some(
                    Pronouncer::from_table(&lex.batch)
                        .map_err(|e| other(e.in_file(&transcript_name).to_string()))?,
                )
            }
            None => None,
        };
        lap("read", &mut t);
        let mut warnings = Vec::new();
        // Untimed words: one alignment over the whole audio gives them times.
        let transcript = match (transcript, &pron) {
            (Some(untimed), Some(pron)) if untimed.words().all(|w| w.start_s.is_none()) => {
                let timed = self.time_words(&id, untimed, &samples, rate, pron)?;
                lap("align_untimed", &mut t);
                Some(timed)
            }
            (given, _) => given,
        };
        let audio_blake3 = blake3_hex(audio_bytes);
        let src = RecordingSource {
            id: &id,
            subset: None,
            audio: SourceFile {
                path: audio_name,
                bytes: audio_bytes,
                blake3: &audio_blake3,
            },
            motion: None,
            transcript: transcript.as_ref().map(|_| SourceFile {
                path: &transcript_name,
                bytes: &[],
                blake3: "",
            }),
        };
        let recordings = ingest_parsed(&src, transcript.as_ref(), &self.ingest)
            .map_err(|e| other(e.to_string()))?;
        warnings.extend(recordings.issues.iter().map(|i| i.error.to_string()));
        let sentences = match &transcript {
            Some(_) => segment::segment(&recordings.batch, &self.segment),
            None => segment::unworded(&recordings.batch, &self.segment),
        }
        .map_err(|e| other(e.to_string()))?;
        warnings.extend(
            sentences
                .issues
                .iter()
                .map(|i| format!("{}: {}", i.item.as_deref().unwrap_or(&id), i.error)),
        );
        let sentences = sentences.batch;
        lap("segment", &mut t);
        let alignments = match &pron {
            Some(pron) if transcript.is_some() => {
                self.align_sentences(&id, &sentences, &samples, rate, pron, &mut warnings)?
            }
            _ => silent_alignments(&sentences)?,
        };
        if alignments.is_empty() {
            return Err(other(format!(
                "{audio_name}: no sentence of {transcript_name} could be aligned: {}",
                warnings.join("; ")
            )));
        }
        let alignment_table =
            gesture_align::table(&id, &alignments).map_err(|e| other(e.to_string()))?;
        lap("align", &mut t);
        let audio = audio_table(&sentences, &samples, rate, &self.audio)
            .map_err(audio_err)?
            .batch;
        lap("audio_features", &mut t);
        let embeddings = word_embeddings(&sentences, &self.embedder)
            .map_err(|e| other(e.to_string()))?
            .batch;
        lap("word_embeddings", &mut t);
        let text = text_features(
            &sentences,
            &alignment_table,
            &embeddings,
            &QuestionSet::builtin(),
            &self.text,
        )
        .map_err(|e| other(e.to_string()))?
        .batch;
        lap("text_features", &mut t);
        let fitted = match (&transcript, &self.audio_only) {
            (Some(_), _) => &self.full,
            (None, Some(a)) => a,
            (None, None) => {
                return Err(other(format!(
                    "{}: without words synthesis needs the audio-only model, which this build has not \
                     trained: add \"audio_only\" to [model] ablations and run `gesture run --until \
                     model_audio_only --build {}`",
                    self.build.display(),
                    self.build.display()
                )));
            }
        };
        let predictor = Predictor {
            name: fitted.name,
            model: fitted.model.as_ref(),
            vectoriser: &fitted.vectoriser,
        };
        let predictions =
            predictions_table(&text, &audio, &[predictor], &self.dae, &self.smoothing)
                .map_err(|e| other(e.to_string()))?
                .batch;
        let predicted =
            model_sentences(&predictions, fitted.name).map_err(|e| other(e.to_string()))?;
        lap("predict", &mut t);
        let bvh = render_sentences(
            &self.posed,
            &predicted,
            &self.render,
            duration_s,
            self.posed.skeleton.fps(),
        )
        .map_err(|e| other(e.to_string()))?;
        lap("render", &mut t);
        Ok(Synthesis {
            bvh,
            model: fitted.name,
            without_words: transcript.is_none(),
            alignments,
            duration_s,
            warnings,
            timings,
            total_s: started.elapsed().as_secs_f64(),
        })
    }

    /// `t` with times from one alignment of all its words over the whole audio.
    fn time_words(
        &self,
        id: &str,
        mut t: Transcript,
        samples: &[f32],
        rate: u32,
        pron: &Pronouncer,
    ) -> Result<Transcript, PipelineError> {
        let rows = [SentenceWords {
            sentence_id: format!("{id}_all"),
            span: None,
            words: t.words().map(|w| w.word.clone()).collect(),
        }];
        let input = gesture_align::recording_input(id, &rows, samples, rate, pron, &self.align)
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

    /// Align each timed sentence; poor fits are kept with a warning, failures left out.
    fn align_sentences(
        &self,
        id: &str,
        sentences: &RecordBatch,
        samples: &[f32],
        rate: u32,
        pron: &Pronouncer,
        warnings: &mut Vec<String>,
    ) -> Result<Vec<SentenceAlignment>, PipelineError> {
        let rows = sentence_words(sentences).map_err(|e| other(e.to_string()))?;
        let input = gesture_align::recording_input(id, &rows, samples, rate, pron, &self.align)
            .map_err(|e| other(e.to_string()))?;
        warnings.extend(input.issues.iter().map(|i| {
            format!(
                "{}: {} (its frames take the mean pose)",
                i.item.as_deref().unwrap_or(id),
                i.error
            )
        }));
        let results = gesture_align::align_recording(&input, &self.acoustic, &self.align);
        let sorted = gesture_align::Sorted::new(&input, results);
        warnings.extend(
            sorted.failed.iter().map(|(id, why)| {
                format!("{id}: not aligned ({why}); its frames take the mean pose")
            }),
        );
        warnings.extend(sorted.poor_fit_warning(self.align.max_transcript_cost));
        Ok(sorted.aligned)
    }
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
