//! The state of acoustic-model training between two rounds, so that a fit
//! killed part way can go on from its last finished round and end with the
//! very model (byte for byte) an uninterrupted fit makes.
//!
//! Training hands a [`TrainCheckpoint`] to its caller after every round;
//! the caller persists it ([`TrainCheckpoint::to_json`], written atomically)
//! and passes it back to [`super::train::train_resumable`] on a rerun. The
//! stages crate does no file I/O: where checkpoints live is the caller's.
//!
//! A checkpoint holds what the rounds carry from one to the next (the
//! model, every utterance's state alignment, the mixture-growth target) and
//! leaves out what is recomputed from the data (global statistics, the
//! variance floor). Floats go through JSON exactly (shortest round-trip
//! text, parsed with serde_json's `float_roundtrip`). It also records the
//! params and a fingerprint of the data, so a checkpoint of another fit is
//! refused rather than continued.

use serde::{Deserialize, Serialize};

use super::model::AcousticModel;
use super::recipe::{TrainParams, Utterance};

/// Version of the checkpoint's layout; bump on any change to it.
pub const CHECKPOINT_FORMAT: u32 = 1;

/// Per frame, the state and whether the frame stayed in the previous
/// frame's graph node (which implies the same state).
pub(super) type StateAlignment = Vec<(usize, bool)>;

/// Which schedule of rounds a checkpoint is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Phase {
    Monophone,
    Triphone,
}

/// What a fit was trained on: sizes (for the message) and a hash of every
/// feature value, pronunciation and pause mark (FNV-1a over 32-bit words).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct DataPrint {
    pub utterances: usize,
    pub frames: usize,
    pub hash: u64,
}

impl DataPrint {
    pub fn of(utts: &[Utterance<'_>]) -> Self {
        let mut h: u64 = 0xcbf2_9ce4_8422_2325;
        let mut mix = |x: u32| h = (h ^ u64::from(x)).wrapping_mul(0x100_0000_01b3);
        for u in utts {
            mix(u.features.len() as u32);
            u.features.iter().for_each(|&x| mix(x.to_bits()));
            mix(u.words.len() as u32);
            for prons in &u.words {
                mix(prons.len() as u32);
                for p in prons {
                    mix(p.len() as u32);
                    p.iter().for_each(|&ph| mix(ph as u32));
                }
            }
            u.pause_after.iter().for_each(|&b| mix(u32::from(b) + 2));
            mix(u32::MAX);
        }
        Self {
            utterances: utts.len(),
            frames: utts.iter().map(Utterance::frames).sum(),
            hash: h,
        }
    }
}

/// Training after some rounds of one phase: enough to run the rest exactly.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainCheckpoint {
    pub format: u32,
    /// The data and params of the fit it belongs to.
    pub data: DataPrint,
    pub params: TrainParams,
    pub phase: Phase,
    /// Rounds of this phase finished: round 0 re-estimates on the phase's
    /// starting alignments, round k >= 1 is the k-th scheduled round; so
    /// the next round to run is `rounds_done`.
    pub rounds_done: usize,
    /// Gaussians in the model when the phase began (sets the growth step).
    pub start_gaussians: usize,
    /// Gaussians the mixture growth aims at after the last round.
    pub target_total: f64,
    pub model: AcousticModel,
    /// Every utterance's state alignment (None: it fits no alignment),
    /// saved as runs of (state, frames).
    #[serde(with = "runs")]
    pub(super) alignments: Vec<Option<StateAlignment>>,
}

impl TrainCheckpoint {
    /// A phase about to begin: no round done yet.
    pub(super) fn start(
        data: DataPrint,
        p: &TrainParams,
        phase: Phase,
        model: AcousticModel,
        alignments: Vec<Option<StateAlignment>>,
    ) -> Self {
        Self {
            format: CHECKPOINT_FORMAT,
            data,
            params: p.clone(),
            phase,
            rounds_done: 0,
            start_gaussians: model.gaussians(),
            target_total: model.gaussians() as f64,
            model,
            alignments,
        }
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("checkpoint serialises")
    }

    /// Parse a saved checkpoint; checks its format and its model.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let mut c: TrainCheckpoint =
            serde_json::from_str(text).map_err(|e| format!("not a training checkpoint: {e}"))?;
        if c.format != CHECKPOINT_FORMAT {
            return Err(format!(
                "checkpoint format {} is not the supported {CHECKPOINT_FORMAT}",
                c.format
            ));
        }
        c.model = c.model.checked()?;
        Ok(c)
    }

    /// Err says why this checkpoint cannot continue a fit on `utts` with `p`.
    pub(super) fn check(&self, utts: &[Utterance<'_>], p: &TrainParams) -> Result<(), String> {
        let data = DataPrint::of(utts);
        if self.data != data {
            return Err(format!(
                "it is from other data ({} utterances, {} frames, hash {:016x}; \
                 this fit has {}, {}, {:016x})",
                self.data.utterances,
                self.data.frames,
                self.data.hash,
                data.utterances,
                data.frames,
                data.hash
            ));
        }
        if self.params != *p {
            return Err("it was trained with other params".into());
        }
        let (rounds, tied) = match self.phase {
            Phase::Monophone => (p.iterations, false),
            Phase::Triphone => (p.triphone_iterations, true),
        };
        if self.rounds_done == 0 || self.rounds_done > rounds + 1 {
            return Err(format!(
                "round {} is outside the schedule",
                self.rounds_done
            ));
        }
        let n = self.model.num_states();
        let fits = self.alignments.len() == utts.len()
            && self.alignments.iter().zip(utts).all(|(a, u)| {
                a.as_ref()
                    .is_none_or(|a| a.len() == u.frames() && a.iter().all(|&(s, _)| s < n))
            });
        if !fits
            || self.model.tree.is_some() != tied
            || !self.target_total.is_finite()
            || self.target_total < 0.0
        {
            return Err("it is inconsistent (alignments, phase or growth target)".into());
        }
        Ok(())
    }
}

/// Alignments as runs `[state, frames]`: a run starts at every frame that
/// did not stay in its node (staying keeps the state), so the runs give
/// back every (state, stayed) in much less text than the pairs.
mod runs {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    use super::StateAlignment;

    type Runs = Vec<Option<Vec<[usize; 2]>>>;

    pub fn serialize<S: Serializer>(
        alis: &[Option<StateAlignment>],
        s: S,
    ) -> Result<S::Ok, S::Error> {
        let runs: Runs = alis
            .iter()
            .map(|a| {
                a.as_ref().map(|a| {
                    let mut out: Vec<[usize; 2]> = Vec::new();
                    for &(state, stayed) in a {
                        match out.last_mut() {
                            Some(run) if stayed && run[0] == state => run[1] += 1,
                            _ => out.push([state, 1]),
                        }
                    }
                    out
                })
            })
            .collect();
        runs.serialize(s)
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Vec<Option<StateAlignment>>, D::Error> {
        let runs = Runs::deserialize(d)?;
        Ok(runs
            .into_iter()
            .map(|a| {
                a.map(|a| {
                    a.iter()
                        .flat_map(|&[state, len]| (0..len).map(move |i| (state, i > 0)))
                        .collect()
                })
            })
            .collect())
    }
}
