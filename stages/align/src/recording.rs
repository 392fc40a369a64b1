//! Aligning one recording: every sentence through its graph, adapted to the
//! recording's speaker (one speaker per recording, as in GENEA) first by
//! fMLLR rounds ([`super::fmllr`]), then by MLLR mean transforms
//! ([`super::mllr`]); and the results sorted into kept, poor fits and
//! failures for the callers.

use std::borrow::Cow;

use rayon::prelude::*;

use super::features::{FRAME_S, Features};
use super::model::AcousticModel;
use super::{
    AlignParams, Aligned, FILLER_LABEL, RecordingInput, SentenceAlignment, SentenceInput, fmllr,
    graph, mllr, train, utterance_in, viterbi,
};
use gesture_lexicon::PHONES;

/// Default rounds of fMLLR adaptation.
pub const ADAPT_PASSES: usize = 4;
/// Default rounds of MLLR mean adaptation after them.
pub const MEAN_ADAPT_PASSES: usize = 1;
/// Row-update sweeps per fMLLR estimate.
const FMLLR_SWEEPS: usize = 3;

/// Every sentence of `input` aligned, in order, after speaker adaptation:
/// - `p.adapt_passes` rounds of: align, estimate an fMLLR transform of the
///   recording's features from every aligned frame (the filler's left out;
///   silence kept, which measured better on `data/unseen`: 18.9 ms phone
///   MAE after two rounds of full transforms against 22.4 ms from speech
///   frames only), align again on the transformed features. A round that
///   cannot change the transform (too little audio,
///   [`fmllr::DIAG_MIN_FRAMES`]) ends them.
/// - then `p.mean_adapt_passes` rounds of: estimate MLLR transforms of the
///   model's means (silence and speech apart, [`mllr::state_classes`]) on
///   the transformed features, align again with the adapted model.
///
/// Only the final pass is scored (its transcript cost, through the free
/// phone loop, under the adapted model).
pub fn align_recording(
    input: &RecordingInput,
    model: &AcousticModel,
    p: &AlignParams,
) -> Vec<Result<SentenceAlignment, String>> {
    // Sentences in parallel, collected in order: the same result at any
    // thread count.
    let pass = |model: &AcousticModel, features: &Features| -> Vec<Result<StatePath, String>> {
        input
            .sentences
            .par_iter()
            .map(|s| align_path(features, s, model))
            .collect()
    };
    // The frames each sentence's path puts in a state (the filler's left
    // out): (recording frame, state).
    let aligned_frames = |results: &[Result<StatePath, String>]| -> Vec<(usize, usize)> {
        let mut frames = Vec::new();
        for (s, r) in input.sentences.iter().zip(results) {
            let Ok(path) = r else { continue };
            for (f, &state) in path.states.iter().enumerate() {
                if state != model.filler_state() {
                    frames.push((s.frames.start + f, state));
                }
            }
        }
        frames
    };
    let mut transform = fmllr::Transform::identity();
    let mut now = Cow::Borrowed(&input.features);
    let mut results = pass(model, &now);
    for _ in 0..p.adapt_passes {
        let mut stats = fmllr::Stats::default();
        for (t, state) in aligned_frames(&results) {
            stats.add(model.gmm(state), input.features.frame(t), now.frame(t));
        }
        let next = stats.estimate(&transform, FMLLR_SWEEPS);
        if next == transform {
            break;
        }
        transform = next;
        now = Cow::Owned(Features {
            data: transform.apply(&input.features.data),
        });
        results = pass(model, &now);
    }
    let mut adapted = Cow::Borrowed(model);
    if p.mean_adapt_passes > 0 {
        let class_of = mllr::state_classes(model);
        for _ in 0..p.mean_adapt_passes {
            let mut stats = vec![mllr::Stats::default(); mllr::CLASSES];
            for (t, state) in aligned_frames(&results) {
                stats[class_of[state]].add(state, adapted.gmm(state), now.frame(t));
            }
            let transforms: Vec<_> = stats.iter().map(|s| s.estimate(&model.states)).collect();
            adapted = Cow::Owned(mllr::adapt(model, &class_of, &transforms));
            results = pass(&adapted, &now);
        }
    }
    // The final paths, scored: one more Viterbi pass each, through the free
    // phone loop.
    input
        .sentences
        .par_iter()
        .zip(results)
        .map(|(s, r)| {
            let path = r?;
            Ok(with_cost(path, &now, s, &adapted))
        })
        .collect()
}

/// A recording's alignment sorted for its callers.
#[derive(Debug, Clone, Default)]
pub struct Sorted {
    /// Aligned sentences, in order (poor fits included).
    pub aligned: Vec<SentenceAlignment>,
    /// Sentences that could not be aligned: (sentence id, why).
    pub failed: Vec<(String, String)>,
}

impl Sorted {
    pub fn new(input: &RecordingInput, results: Vec<Result<SentenceAlignment, String>>) -> Self {
        let mut out = Self::default();
        for (s, r) in input.sentences.iter().zip(results) {
            match r {
                Ok(a) => out.aligned.push(a),
                Err(why) => out.failed.push((s.sentence_id.clone(), why)),
            }
        }
        out
    }

    /// One warning naming the poor fits and why, if any.
    pub fn poor_fit_warning(&self, p: &AlignParams) -> Option<String> {
        let poor: Vec<String> = self
            .aligned
            .iter()
            .filter_map(|a| {
                let why = mismatch_reasons(a, p);
                (!why.is_empty()).then(|| format!("{}: {}", a.sentence_id, why.join("; ")))
            })
            .collect();
        (!poor.is_empty()).then(|| {
            format!(
                "mismatch: {} of {} sentences do not fit their words ({}): check the transcript \
                 (a voice unlike the model's corpus costs more too)",
                poor.len(),
                self.aligned.len(),
                poor.join(" | ")
            )
        })
    }
}

/// The four tests of fit, each as its measure over its cut-off in
/// [`AlignParams`] (over 1: the test fails) with the reason it gives (the
/// README shows the calibration): the transcript cost (the forced
/// alignment's log-likelihood per frame below a free phone loop's); the
/// share of the speech the free loop hears that the transcript's words
/// leave out (the filler, and speech inside silences: what a short or
/// partial transcript leaves); the cost over that of the words shuffled
/// (wrong words fit no better in their order); and the longest phone that
/// is not a silence (what a transcript with too few words stretches over
/// the speech).
fn fit_tests(a: &SentenceAlignment, p: &AlignParams) -> Vec<(f64, String)> {
    let mut out = vec![(
        a.transcript_cost / p.max_transcript_cost,
        format!(
            "the alignment scores {:.2} nats per frame below a free phone loop \
             (align.max_transcript_cost = {})",
            a.transcript_cost, p.max_transcript_cost
        ),
    )];
    let share = a.untranscribed_share();
    out.push((
        share / p.max_untranscribed_share,
        format!(
            "{:.0}% of the speech ({:.2} of {:.2} s) is not in the transcript's words \
             (align.max_untranscribed_share = {})",
            100.0 * share,
            a.untranscribed_s + a.speech_in_silence_s,
            a.heard_speech_s,
            p.max_untranscribed_share
        ),
    ));
    if let Some(r) = a.order_ratio() {
        out.push((
            r / p.max_order_ratio,
            format!(
                "the words in a shuffled order fit the audio about as well ({:.2} against \
                 {:.2} nats per frame, ratio {r:.2}; align.max_order_ratio = {})",
                a.transcript_cost,
                a.shuffled_cost.unwrap_or(0.0),
                p.max_order_ratio
            ),
        ));
    }
    if let Some(x) = a.longest_phone() {
        out.push((
            (x.end_s - x.start_s) / p.max_phone_s,
            format!(
                "the phone {} at {:.2} s lasts {:.2} s (align.max_phone_s = {})",
                x.label,
                x.start_s,
                x.end_s - x.start_s,
                p.max_phone_s
            ),
        ));
    }
    out
}

/// How badly `a` fits its transcript: the largest of the four tests'
/// measures over their cut-offs ([`fit_tests`]); over 1 is a mismatch. One
/// number to rank sentences by (the README's ROC is over it).
pub fn misfit(a: &SentenceAlignment, p: &AlignParams) -> f64 {
    fit_tests(a, p)
        .into_iter()
        .map(|(x, _)| x)
        .fold(0.0, f64::max)
}

/// Why `a` does not fit its transcript: the reason of every failed test
/// ([`fit_tests`]); empty when it fits.
pub fn mismatch_reasons(a: &SentenceAlignment, p: &AlignParams) -> Vec<String> {
    fit_tests(a, p)
        .into_iter()
        .filter(|(x, _)| *x > 1.0)
        .map(|(_, why)| why)
        .collect()
}

/// The message for a sentence whose audio does not fit its transcript.
pub fn mismatch_message(a: &SentenceAlignment, p: &AlignParams) -> String {
    format!(
        "mismatch: audio does not match the transcript: {}",
        mismatch_reasons(a, p).join("; ")
    )
}

/// A sentence's alignment and the HMM state of each of its frames.
struct StatePath {
    /// Its transcript cost and speech measures still 0 (see [`with_cost`]).
    alignment: SentenceAlignment,
    states: Vec<usize>,
    /// Per frame: aligned to a silence (`sil`, `sp`; not the filler).
    in_silence: Vec<bool>,
    /// Log-likelihood of the forced alignment.
    log_lik: f64,
}

/// One sentence aligned over `features`, with the state of every frame.
fn align_path(
    features: &Features,
    s: &SentenceInput,
    model: &AcousticModel,
) -> Result<StatePath, String> {
    let utt = utterance_in(features, s);
    let Some((g, path)) = train::align_one(model, &utt, true) else {
        return Err(format!(
            "too short for its phone string: {} frames of 10 ms for at least {} HMM states",
            utt.frames(),
            graph::build(model, &utt.words, false).min_frames
        ));
    };
    let t0 = s.frames.start;
    let time = |f: usize| ((t0 + f) as f64 * FRAME_S * 1e6).round() / 1e6;
    let mut phones: Vec<Aligned> = Vec::new();
    let mut words: Vec<Aligned> = Vec::new();
    let mut last_w: Option<usize> = None;
    let mut f = 0;
    let mut filler_frames = 0;
    while f < path.nodes.len() {
        let slot_id = g.nodes[path.nodes[f]].slot;
        let mut e = f + 1;
        while e < path.nodes.len() && g.nodes[path.nodes[e]].slot == slot_id {
            e += 1;
        }
        let slot = &g.slots[slot_id];
        let (start_s, end_s) = (time(f), time(e));
        let label = PHONES[slot.phone].to_string();
        if slot.filler {
            filler_frames += e - f;
        }
        match slot.word {
            Some(w) => {
                if last_w != Some(w) {
                    words.push(Aligned {
                        label: s.words[w].0.clone(),
                        start_s,
                        end_s,
                        word_index: None,
                        token: Some(s.words[w].1 as i32),
                        stress: None,
                    });
                    last_w = Some(w);
                }
                let wi = words.len() - 1;
                words[wi].end_s = end_s;
                let stress = s.prons[w][slot.pron].1[slot.position];
                phones.push(Aligned {
                    label,
                    start_s,
                    end_s,
                    word_index: Some(wi as i32),
                    token: None,
                    stress: (stress >= 0).then_some(i32::from(stress)),
                });
            }
            None => {
                last_w = None;
                let silence = Aligned {
                    label,
                    start_s,
                    end_s,
                    word_index: None,
                    token: None,
                    stress: None,
                };
                // Untranscribed speech: `spn` (MFA's spoken noise) in the
                // word tier; a pause (`sp`) to the phone features.
                let word_label = if slot.filler {
                    FILLER_LABEL
                } else {
                    &silence.label
                };
                words.push(Aligned {
                    label: word_label.to_string(),
                    ..silence.clone()
                });
                phones.push(silence);
            }
        }
        f = e;
    }
    let states = path.nodes.iter().map(|&n| g.nodes[n].state).collect();
    let in_silence = path
        .nodes
        .iter()
        .map(|&n| {
            let slot = &g.slots[g.nodes[n].slot];
            slot.word.is_none() && !slot.filler
        })
        .collect();
    let alignment = SentenceAlignment {
        sentence_id: s.sentence_id.clone(),
        words,
        phones,
        transcript_cost: 0.0,
        untranscribed_s: filler_frames as f64 * FRAME_S,
        speech_in_silence_s: 0.0,
        heard_speech_s: 0.0,
        shuffled_cost: None,
    };
    Ok(StatePath {
        alignment,
        states,
        in_silence,
        log_lik: path.log_lik,
    })
}

/// `path`'s alignment with its transcript cost (the free phone loop's
/// log-likelihood on the same frames minus the forced alignment's, per
/// frame) and the speech the loop hears: in all, and where the forced
/// alignment has a silence.
fn with_cost(
    path: StatePath,
    features: &Features,
    s: &SentenceInput,
    model: &AcousticModel,
) -> SentenceAlignment {
    let utt = utterance_in(features, s);
    let free_graph = graph::phone_loop(model);
    let free_path = viterbi::viterbi(&free_graph, model, utt.features);
    let free = free_path.as_ref().map_or(path.log_lik, |p| p.log_lik);
    let heard: Vec<bool> = free_path.map_or_else(Vec::new, |p| {
        p.nodes
            .iter()
            .map(|&n| {
                let phone = free_graph.slots[free_graph.nodes[n].slot].phone;
                !gesture_lexicon::alignment::is_silence_label(PHONES[phone])
            })
            .collect()
    });
    let heard_frames = heard.iter().filter(|&&h| h).count();
    let in_silence = heard
        .iter()
        .zip(&path.in_silence)
        .filter(|(h, s)| **h && **s)
        .count();
    let per_frame = |log_lik: f64| (free - log_lik).max(0.0) / path.states.len() as f64;
    let shuffled_cost = shuffled(s)
        .and_then(|x| align_path(features, &x, model).ok())
        .map(|x| per_frame(x.log_lik));
    SentenceAlignment {
        transcript_cost: per_frame(path.log_lik),
        speech_in_silence_s: in_silence as f64 * FRAME_S,
        heard_speech_s: heard_frames as f64 * FRAME_S,
        shuffled_cost,
        ..path.alignment
    }
}

/// Fewest words a sentence needs for the order test: fewer words have too
/// few orders to tell (four words shuffled cost as much as in order).
pub const MIN_ORDER_WORDS: usize = 8;

/// `s` with its words in a shuffled order, seeded by its id (None under
/// [`MIN_ORDER_WORDS`] words).
fn shuffled(s: &SentenceInput) -> Option<SentenceInput> {
    if s.words.len() < MIN_ORDER_WORDS {
        return None;
    }
    let mut order: Vec<usize> = (0..s.words.len()).collect();
    let mut rng = gesture_core::rng::Rng::new(gesture_core::rng::seed_of(&s.sentence_id, 0));
    for i in (1..order.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        order.swap(i, j);
    }
    Some(SentenceInput {
        sentence_id: s.sentence_id.clone(),
        frames: s.frames.clone(),
        words: order.iter().map(|&k| s.words[k].clone()).collect(),
        prons: order.iter().map(|&k| s.prons[k].clone()).collect(),
        pause_after: order.iter().map(|&k| s.pause_after[k]).collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn phone(label: &str, start_s: f64, end_s: f64) -> Aligned {
        Aligned {
            label: label.into(),
            start_s,
            end_s,
            word_index: None,
            token: None,
            stress: None,
        }
    }

    fn sentence(phones: Vec<Aligned>, cost: f64, left_out_s: f64) -> SentenceAlignment {
        SentenceAlignment {
            sentence_id: "s".into(),
            words: Vec::new(),
            phones,
            transcript_cost: cost,
            untranscribed_s: 0.0,
            speech_in_silence_s: left_out_s,
            heard_speech_s: 10.0,
            shuffled_cost: None,
        }
    }

    #[test]
    fn each_cut_off_gives_its_own_reason() {
        let p = AlignParams::default();
        let fits = sentence(
            vec![phone("AH", 0.0, 0.3), phone("sil", 0.3, 5.0)],
            1.0,
            1.0,
        );
        assert!(mismatch_reasons(&fits, &p).is_empty());
        // Its largest measure: a tenth of the speech left out.
        assert!((misfit(&fits, &p) - 0.1 / p.max_untranscribed_share).abs() < 1e-12);
        let stretched = sentence(vec![phone("T", 1.0, 9.0)], 1.0, 0.0);
        let why = mismatch_reasons(&stretched, &p);
        assert_eq!(why.len(), 1);
        assert!((misfit(&stretched, &p) - 8.0 / p.max_phone_s).abs() < 1e-12);
        assert!(
            why[0].contains("the phone T at 1.00 s lasts 8.00 s"),
            "{why:?}"
        );
        let partial = sentence(vec![phone("AH", 0.0, 0.3)], 4.0, 3.0);
        let why = mismatch_reasons(&partial, &p);
        assert_eq!(why.len(), 2, "{why:?}");
        assert!(why[0].contains("4.00 nats per frame"), "{why:?}");
        assert!(
            why[1].contains("30% of the speech (3.00 of 10.00 s)"),
            "{why:?}"
        );
        assert!(mismatch_message(&partial, &p).starts_with("mismatch: "));
    }
}
