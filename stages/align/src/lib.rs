//! Forced alignment: word and phone time stamps for every sentence (paper
//! section 2.1.2), with a native GMM-HMM aligner trained on the corpus
//! itself from a flat start, the recipe of the Montreal Forced Aligner 1.x
//! that the paper used (see [`train`]), and no external install or model.
//!
//! Each sentence is aligned over its transcript span widened by `pad_s` on
//! both sides (at most half way to the neighbouring sentences), through the
//! graph optional `sil`, words with their pronunciations, between words an
//! optional pause (`sp` or `sil`) and an optional filler for untranscribed
//! speech, optional `sil` ([`graph`]). A recording is one speaker: its
//! alignment is adapted to it by fMLLR, then MLLR of the means
//! ([`recording`], [`fmllr`], [`mllr`]).
//! Times are on the 10 ms frame grid of [`features`]; silences are explicit
//! rows (`sil`, `sp`), untranscribed speech a `spn` word row. Alignments to
//! and from Praat TextGrids are in [`textgrids`].

pub mod checkpoint;
pub mod features;
pub mod fmllr;
pub mod gmm;
pub mod graph;
pub mod mllr;
pub mod model;
pub mod recipe;
pub mod recording;
pub mod score;
pub mod textgrids;
pub mod train;
pub mod tree;
pub mod viterbi;

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use features::{FRAME_S, Features};
use gesture_core::error::{InputError, Issue};
use gesture_core::output::ShardOutput;
use gesture_lexicon::pronouncer::{PhonePron, Pronouncer};
use gesture_lexicon::sentences::SentenceWords;
use model::AcousticModel;
use train::{TrainParams, Utterance};

pub use gesture_lexicon::alignment::{
    Aligned, FILLER_LABEL, SentenceAlignment, from_table, is_silence_label, table,
};
pub use recording::{
    ADAPT_PASSES, MEAN_ADAPT_PASSES, Sorted, align_recording, misfit, mismatch_reasons,
};

/// Code version of the align stage; bump when its output changes.
pub const VERSION: u32 = 6;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AlignParams {
    /// Audio kept on each side of a sentence's transcript span, s (at most
    /// half the pause to the neighbouring sentence).
    pub pad_s: f64,
    /// Corpus folder holding `<recording_id>.TextGrid` files (e.g. from MFA)
    /// to import instead of aligning those recordings; "" aligns everything.
    pub import_textgrids: String,
    /// A sentence whose forced alignment scores more than this many nats
    /// per 10 ms frame below a free phone loop on the same audio (the best
    /// any transcript could do) is dropped as a transcript/audio mismatch.
    pub max_transcript_cost: f64,
    /// ... or whose words leave out more than this share of the speech a
    /// free phone loop hears (the filler, and speech inside silences) ...
    pub max_untranscribed_share: f64,
    /// ... or that stretches a phone (not a silence) over more than this
    /// many seconds ...
    pub max_phone_s: f64,
    /// ... or whose transcript cost is more than this share of the cost of
    /// its words in a shuffled order (sentences of at least
    /// [`recording::MIN_ORDER_WORDS`] words): right words fit much better in
    /// their order, wrong words no better.
    pub max_order_ratio: f64,
    /// Speaker adaptation: rounds of fMLLR estimation, each followed by a
    /// realignment of the recording (one speaker per recording, as in
    /// GENEA); 0 aligns once with the model as it is ([`fmllr`]).
    pub adapt_passes: usize,
    /// Then rounds of MLLR adaptation of the model's means (silence and
    /// speech apart), each followed by a realignment ([`mllr`]).
    pub mean_adapt_passes: usize,
    pub train: TrainParams,
}

impl Default for AlignParams {
    fn default() -> Self {
        Self {
            pad_s: 1.0,
            import_textgrids: String::new(),
            max_transcript_cost: 3.5,
            max_untranscribed_share: 0.15,
            max_phone_s: 2.5,
            max_order_ratio: 0.82,
            adapt_passes: ADAPT_PASSES,
            mean_adapt_passes: MEAN_ADAPT_PASSES,
            train: TrainParams::default(),
        }
    }
}

/// A sentence ready to align: its frames of the recording and pronunciations.
#[derive(Debug, Clone)]
pub struct SentenceInput {
    pub sentence_id: String,
    /// Recording frames (10 ms) of the window.
    pub frames: std::ops::Range<usize>,
    /// Normalised words and the transcript word (index in the sentence) each came from.
    pub words: Vec<(String, usize)>,
    /// Per word, its pronunciations: (phone indices, stress per phone).
    pub prons: Vec<Vec<PhonePron>>,
    /// Per word, whether its transcript word ends in pause punctuation.
    pub pause_after: Vec<bool>,
}

/// One recording's features and alignable sentences.
#[derive(Debug, Clone)]
pub struct RecordingInput {
    pub recording_id: String,
    pub features: Features,
    pub sentences: Vec<SentenceInput>,
    /// Sentences that cannot be aligned at all (untimed, no words).
    pub issues: Vec<Issue>,
}

impl RecordingInput {
    pub fn utterances(&self) -> Vec<Utterance<'_>> {
        self.sentences.iter().map(|s| self.utterance(s)).collect()
    }

    fn utterance<'a>(&'a self, s: &SentenceInput) -> Utterance<'a> {
        utterance_in(&self.features, s)
    }
}

/// `s` over `features` (the recording's, or their adapted form).
fn utterance_in<'a>(features: &'a Features, s: &SentenceInput) -> Utterance<'a> {
    Utterance {
        features: features.slice(s.frames.clone()),
        words: s
            .prons
            .iter()
            .map(|p| p.iter().map(|(ph, _)| ph.clone()).collect())
            .collect(),
        pause_after: s.pause_after.clone(),
    }
}

fn param_error(field: &str, why: String) -> InputError {
    InputError::at(format!("align.{field}"), why)
}

/// The audio window of timed sentence `k` of `timed` (row, start_s, end_s):
/// its span widened by `pad` but at most half way to its neighbours.
fn window(timed: &[(usize, f64, f64)], k: usize, pad: f64) -> (f64, f64) {
    let (_, start, end) = timed[k];
    let lo_limit = if k > 0 {
        (timed[k - 1].2 + start) / 2.0
    } else {
        0.0
    };
    let hi_limit = timed
        .get(k + 1)
        .map_or(f64::INFINITY, |n| (end + n.1) / 2.0);
    (
        (start - pad).max(lo_limit.min(start)).max(0.0),
        (end + pad).min(hi_limit.max(end)),
    )
}

fn timed_rows(rows: &[SentenceWords]) -> Vec<(usize, f64, f64)> {
    rows.iter()
        .enumerate()
        .filter_map(|(i, r)| r.span.map(|(a, b)| (i, a, b)))
        .collect()
}

/// Features and sentence windows of one recording (`rows` from
/// [`sentence_words`](crate::tables::segment::sentence_words)). A recording whose only sentence is untimed (a plain
/// text transcript) is aligned over its whole audio.
pub fn recording_input(
    recording_id: &str,
    rows: &[SentenceWords],
    samples: &[f32],
    rate: u32,
    pron: &Pronouncer,
    p: &AlignParams,
) -> Result<RecordingInput, InputError> {
    if !(p.pad_s >= 0.0 && p.pad_s.is_finite()) {
        return Err(param_error(
            "pad_s",
            format!("must be >= 0, got {}", p.pad_s),
        ));
    }
    let features = features::features(samples, rate)?;
    let total = features.frames();
    let whole = [(0, 0.0, total as f64 * FRAME_S)];
    let timed = match rows {
        [only] if only.span.is_none() => whole.to_vec(),
        _ => timed_rows(rows),
    };
    let mut issues = Vec::new();
    let mut out = Vec::new();
    for (k, &(i, start, end)) in timed.iter().enumerate() {
        let row = &rows[i];
        let (lo, hi) = window(&timed, k, p.pad_s);
        let frames = ((lo / FRAME_S).floor() as usize).min(total)
            ..((hi / FRAME_S).ceil() as usize).min(total);
        let words = pron.sentence_words(&row.words);
        if words.is_empty() {
            issues.push(Issue::dropped(
                &row.sentence_id,
                InputError::new("no pronounceable words; not aligned"),
            ));
            continue;
        }
        if frames.is_empty() {
            issues.push(Issue::dropped(
                &row.sentence_id,
                InputError::new(format!(
                    "lies beyond the audio ({:.2} s): {start:.2}-{end:.2} s; not aligned",
                    total as f64 * FRAME_S
                )),
            ));
            continue;
        }
        let prons = words.iter().map(|(w, _)| pron.prons(w).to_vec()).collect();
        // Only the last word made from a transcript word can take its punctuation.
        let pause_after = (0..words.len())
            .map(|k| {
                let token = words[k].1;
                words.get(k + 1).is_none_or(|n| n.1 != token)
                    && row.words[token].ends_with([',', ';', ':', '.', '!', '?', '-'])
            })
            .collect();
        out.push(SentenceInput {
            sentence_id: row.sentence_id.clone(),
            frames,
            words,
            prons,
            pause_after,
        });
    }
    if rows.len() > 1 {
        for r in rows.iter().filter(|r| r.span.is_none()) {
            issues.push(Issue::dropped(
                &r.sentence_id,
                InputError::new("the transcript has no word times for this sentence; not aligned"),
            ));
        }
    }
    Ok(RecordingInput {
        recording_id: recording_id.to_string(),
        features,
        sentences: out,
        issues,
    })
}

/// Train the acoustic model on every sentence of `inputs`.
pub fn train_model(
    inputs: &[&RecordingInput],
    p: &AlignParams,
) -> Result<AcousticModel, train::TrainError> {
    train_model_resumable(inputs, p, None, &mut |_| {})
}

/// [`train_model`] that checkpoints and resumes (see [`checkpoint`]):
/// `on_round` gets the state after every round, for the caller to save;
/// `resume`, such a state of the same inputs and params, goes on from there
/// to the very model an uninterrupted run makes.
pub fn train_model_resumable(
    inputs: &[&RecordingInput],
    p: &AlignParams,
    resume: Option<checkpoint::TrainCheckpoint>,
    on_round: &mut dyn FnMut(&checkpoint::TrainCheckpoint),
) -> Result<AcousticModel, train::TrainError> {
    let utts: Vec<Utterance<'_>> = inputs.iter().flat_map(|r| r.utterances()).collect();
    train::train_resumable(&utts, &p.train, resume, on_round)
}

/// Align every sentence of one recording: the `alignments` shard, with a
/// `dropped` issue for each sentence that could not be aligned.
pub fn alignments_table(
    input: &RecordingInput,
    model: &AcousticModel,
    p: &AlignParams,
) -> Result<ShardOutput, InputError> {
    let mut issues = input.issues.clone();
    let sorted = Sorted::new(input, align_recording(input, model, p));
    let mut done = Vec::new();
    for a in sorted.aligned {
        if !recording::mismatch_reasons(&a, p).is_empty() {
            let why = recording::mismatch_message(&a, p);
            issues.push(Issue::dropped(&a.sentence_id, InputError::new(why)));
        } else {
            done.push(a);
        }
    }
    for (id, why) in sorted.failed {
        issues.push(Issue::dropped(&id, InputError::new(why)));
    }
    let mut stats = BTreeMap::new();
    stats.insert("sentences".into(), done.len() as f64);
    stats.insert(
        "dropped".into(),
        (input.sentences.len() - done.len()) as f64,
    );
    stats.insert(
        "frames".into(),
        input.sentences.iter().map(|s| s.frames.len() as f64).sum(),
    );
    let batch = table(&input.recording_id, &done)?;
    Ok(ShardOutput::new(batch, issues, stats))
}
