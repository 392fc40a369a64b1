//! The named dimensions of the model's input vector: the feature groups
//! (what ablations switch off), their order, and the name of every
//! dimension. Owns the group names and the order; the values are
//! [`super::vector`]'s.

use serde::{Deserialize, Serialize};

use crate::features::{Bme, POSITIONS};
use crate::questions::QuestionSet;
use gesture_lexicon::PHONES;

/// A feature group; ablations switch groups off (`[model] inputs`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Group {
    /// Current phone, one-hot over the 41 phones.
    Phone,
    /// The frame's place in its phone, B/M/E.
    FramePosition,
    /// The phone's answers to the acoustic-class questions.
    Questions,
    /// The phones two before, one before, one after, two after, one-hot each.
    Context,
    /// The frame's word's embedding (z-normalised; 0 in silence).
    Embedding,
    /// B/M/E of phone in syllable ... phrase in sentence.
    Structure,
    /// The lexical stress of the frame's syllable, one-hot 0/1/2 (none in
    /// silence). Not in the paper's Table 1: our addition, since stressed
    /// syllables are where beats fall (the paper's 2.2.2 cites it as a
    /// gesture cue, and the demo's README shows the dev-split gain).
    Stress,
    /// MFCCs, log F0, energy and their deltas (z-normalised).
    Audio,
}

impl Group {
    /// The paper's vector (Table 1 and the audio): 412 values per frame.
    pub const PAPER: [Group; 7] = [
        Group::Phone,
        Group::FramePosition,
        Group::Questions,
        Group::Context,
        Group::Embedding,
        Group::Structure,
        Group::Audio,
    ];

    /// Every group, in vector order (the paper's Table 1 with stress, then audio).
    pub const ALL: [Group; 8] = [
        Group::Phone,
        Group::FramePosition,
        Group::Questions,
        Group::Context,
        Group::Embedding,
        Group::Structure,
        Group::Stress,
        Group::Audio,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Group::Phone => "phone",
            Group::FramePosition => "frame_position",
            Group::Questions => "questions",
            Group::Context => "context",
            Group::Embedding => "embedding",
            Group::Structure => "structure",
            Group::Stress => "stress",
            Group::Audio => "audio",
        }
    }
}

/// The audio columns of the vector after the MFCCs (audio_features' `voiced` is left out).
pub const AUDIO_SCALARS: [&str; 4] = ["log_f0", "energy", "delta_log_f0", "delta_energy"];
/// Context slots, in vector order, named as the text_features columns.
pub const CONTEXT: [&str; 4] = ["prev2", "prev", "next", "next2"];

/// One dimension of the vector.
#[derive(Debug, Clone, PartialEq)]
pub struct Dim {
    pub group: Group,
    /// e.g. `phone=AA`, `question=Vowel`, `prev=sil`, `embedding[3]`,
    /// `word_in_phrase=E`, `mfcc[0]`, `log_f0`.
    pub name: String,
}

/// The dimensions of `groups` (in [`Group::ALL`] order, whatever the order given).
pub fn layout(
    groups: &[Group],
    questions: &QuestionSet,
    embedding: usize,
    numcep: usize,
) -> Vec<Dim> {
    let mut out = Vec::new();
    let mut push = |group, name: String| out.push(Dim { group, name });
    for g in Group::ALL.into_iter().filter(|g| groups.contains(g)) {
        match g {
            Group::Phone => PHONES.iter().for_each(|p| push(g, format!("phone={p}"))),
            Group::FramePosition => Bme::ALL
                .iter()
                .for_each(|b| push(g, format!("frame_in_phone={}", b.as_str()))),
            Group::Questions => questions
                .questions
                .iter()
                .for_each(|q| push(g, format!("question={}", q.name))),
            Group::Context => {
                for c in CONTEXT {
                    PHONES.iter().for_each(|p| push(g, format!("{c}={p}")));
                }
            }
            Group::Embedding => (0..embedding).for_each(|d| push(g, format!("embedding[{d}]"))),
            Group::Structure => {
                for p in POSITIONS {
                    Bme::ALL
                        .iter()
                        .for_each(|b| push(g, format!("{p}={}", b.as_str())));
                }
            }
            Group::Stress => (0..3).for_each(|k| push(g, format!("stress={k}"))),
            Group::Audio => {
                (0..numcep).for_each(|d| push(g, format!("mfcc[{d}]")));
                AUDIO_SCALARS.iter().for_each(|s| push(g, s.to_string()));
            }
        }
    }
    out
}
