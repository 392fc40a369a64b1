//! The acoustic model: HMM topology over the 41-phone set and one diagonal
//! GMM per emitting state, saved as one versioned JSON document
//! (`acoustic_model.json`, format [`FORMAT`]).
//!
//! Topology (monophone, MFA 1.x): every speech phone has 3 left-to-right
//! states with self-loops; `sil` has 5; `sp` is a tee model (skippable in the
//! utterance graph) whose one state is `sil`'s middle state.

use serde::{Deserialize, Serialize};

use super::features::{DIMS, FRAME_S, NUM_CEPS, SAMPLE_RATE};
use super::gmm::DiagGmm;
use super::tree::ContextTree;
use gesture_lexicon::PHONES;

/// Version of the saved model's layout; bump on any change to it.
pub const FORMAT: u32 = 1;
pub const SPEECH_STATES: usize = 3;
pub const SIL_STATES: usize = 5;

pub fn sil_phone() -> usize {
    PHONES
        .iter()
        .position(|&p| p == "sil")
        .expect("sil in PHONES")
}

pub fn sp_phone() -> usize {
    PHONES
        .iter()
        .position(|&p| p == "sp")
        .expect("sp in PHONES")
}

/// What the features were (checked when a saved model is used).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FeatureSpec {
    pub sample_rate: u32,
    pub frame_s: f64,
    pub num_ceps: usize,
    pub dims: usize,
    /// Where cepstral means were taken: "recording".
    pub cmn: String,
}

impl FeatureSpec {
    pub fn current() -> Self {
        Self {
            sample_rate: SAMPLE_RATE,
            frame_s: FRAME_S,
            num_ceps: NUM_CEPS,
            dims: DIMS,
            cmn: "recording".into(),
        }
    }
}

/// How the model was trained, for the record.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct TrainingInfo {
    /// Fingerprint of the training inputs and params (the pipeline's cache key).
    pub key: String,
    pub utterances: usize,
    pub frames: usize,
    pub iterations: usize,
    pub gaussians: usize,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AcousticModel {
    pub format: u32,
    pub features: FeatureSpec,
    /// Phone symbols, in the order `phone_states` is indexed.
    pub phones: Vec<String>,
    /// Emitting states of each phone, in order.
    pub phone_states: Vec<Vec<usize>>,
    /// Self-loop probability of each state.
    pub self_loop: Vec<f32>,
    pub states: Vec<DiagGmm>,
    /// Context-dependent tying of the speech phones' states (triphones);
    /// None for a monophone model.
    #[serde(default)]
    pub tree: Option<ContextTree>,
    pub training: TrainingInfo,
    /// The garbage state's density, pooled from the speech states (see
    /// [`AcousticModel::with_filler`]); derived, not saved. Its state index
    /// is [`AcousticModel::filler_state`], one past `states`.
    #[serde(skip)]
    pub filler: Option<DiagGmm>,
}

/// Self-loop probability of the filler state (a mean stay of 10 frames).
pub const FILLER_SELF_LOOP: f32 = 0.9;
/// Log-likelihood the filler gives up per frame, nats. The pooled density
/// fits any speech about as well as its best state, so without a price a
/// voice unlike the model's would spill into it. Measured on the spliced
/// test sets (`tests/spliced_corpus.py`) with the demo-trained model,
/// boundaries within 25 ms next to inserted speech / next to inserted
/// pauses / unseen-voice phone MAE: 0 nats 76.9% / 93.2% / 43.7 ms,
/// 4: 78.1 / 95.0 / 31.6, 8: 77.5 / 96.2 / 30.9, 12: 75.7 / 96.7 / 29.2,
/// 10 (chosen): 75.7 / 96.7 / 30.4, 16: 72.2 / 97.0 / 29.3; no filler:
/// 35.8 / 96.7 / 29.6.
pub const FILLER_PENALTY: f32 = 10.0;

impl AcousticModel {
    /// The topology with every state set to `init`.
    pub fn flat(init: &DiagGmm) -> Self {
        let mut phone_states = Vec::new();
        let mut next = 0;
        let sp = sp_phone();
        for (p, &name) in PHONES.iter().enumerate() {
            if p == sp {
                phone_states.push(Vec::new());
                continue;
            }
            let n = if name == "sil" {
                SIL_STATES
            } else {
                SPEECH_STATES
            };
            phone_states.push((next..next + n).collect());
            next += n;
        }
        let sil = &phone_states[sil_phone()];
        phone_states[sp] = vec![sil[SIL_STATES / 2]];
        Self {
            format: FORMAT,
            features: FeatureSpec::current(),
            phones: PHONES.iter().map(|s| s.to_string()).collect(),
            phone_states,
            self_loop: vec![0.75; next],
            states: vec![init.clone(); next],
            tree: None,
            training: TrainingInfo::default(),
            filler: None,
        }
    }

    /// The model with its filler density: every component of every speech
    /// state (silence left out), each state weighing the same, scaled down
    /// by [`FILLER_PENALTY`] (a density that integrates to less than one).
    pub fn with_filler(mut self) -> Self {
        let sil = &self.phone_states[sil_phone()];
        let speech: Vec<&DiagGmm> = (0..self.states.len())
            .filter(|s| !sil.contains(s))
            .map(|s| &self.states[s])
            .collect();
        let share = (-FILLER_PENALTY).exp() / speech.len().max(1) as f32;
        let (mut w, mut m, mut v) = (Vec::new(), Vec::new(), Vec::new());
        for g in &speech {
            w.extend(g.weights.iter().map(|x| x * share));
            m.extend_from_slice(&g.means);
            v.extend_from_slice(&g.vars);
        }
        self.filler = (!w.is_empty()).then(|| DiagGmm::new(w, m, v));
        self
    }

    /// The filler's state index (one past the model's states).
    pub fn filler_state(&self) -> usize {
        self.states.len()
    }

    /// The output density of state `s`, the filler's included.
    pub fn gmm(&self, s: usize) -> &DiagGmm {
        match (s == self.states.len(), &self.filler) {
            (true, Some(f)) => f,
            _ => &self.states[s],
        }
    }

    /// Self-loop probability of state `s`, the filler's included.
    pub fn self_loop_of(&self, s: usize) -> f32 {
        self.self_loop.get(s).copied().unwrap_or(FILLER_SELF_LOOP)
    }

    /// The states of `phone` between contexts `left` and `right` (phone
    /// indices, or [`super::tree::BOUNDARY`] at a word edge).
    pub fn states_for(&self, phone: usize, left: usize, right: usize) -> Vec<usize> {
        let mono = &self.phone_states[phone];
        match &self.tree {
            Some(t) if t.roots.get(phone).is_some_and(|r| !r.is_empty()) => (0..mono.len())
                .map(|k| t.state(phone, k, left, right).unwrap_or(mono[k]))
                .collect(),
            _ => mono.clone(),
        }
    }

    pub fn num_states(&self) -> usize {
        self.states.len()
    }

    pub fn gaussians(&self) -> usize {
        self.states.iter().map(DiagGmm::components).sum()
    }

    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("model serialises")
    }

    /// Parse a saved model; checks the format and that the features match.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let m: AcousticModel =
            serde_json::from_str(text).map_err(|e| format!("not an acoustic model: {e}"))?;
        m.checked()
    }

    /// A deserialised model checked (format, features, phone set, indices)
    /// and made ready to score; for documents that embed a model.
    pub fn checked(mut self) -> Result<Self, String> {
        let m = &mut self;
        if m.format != FORMAT {
            return Err(format!(
                "model format {} is not the supported {FORMAT}; retrain it",
                m.format
            ));
        }
        if m.features != FeatureSpec::current() {
            return Err(format!(
                "model was trained on other features ({:?}); retrain it",
                m.features
            ));
        }
        if m.phones
            .iter()
            .map(String::as_str)
            .ne(PHONES.iter().copied())
        {
            return Err("model has another phone set; retrain it".into());
        }
        let n = m.states.len();
        let bad_leaf = m.tree.as_ref().is_some_and(|t| {
            t.nodes.iter().any(|node| match node {
                super::tree::TreeNode::Leaf(s) => *s >= n,
                super::tree::TreeNode::Split { yes, no, .. } => {
                    *yes >= t.nodes.len() || *no >= t.nodes.len()
                }
            }) || t.roots.iter().flatten().any(|&r| r >= t.nodes.len())
        });
        let bad_state = bad_leaf || m.phone_states.iter().flatten().any(|&s| s >= n);
        let bad_gmm = m.states.iter().any(|g| {
            g.weights.is_empty()
                || g.means.len() != g.components() * DIMS
                || g.vars.len() != g.components() * DIMS
                || g.vars.iter().any(|&v| !(v > 0.0 && v.is_finite()))
        });
        if bad_state || bad_gmm || m.self_loop.len() != n || m.phone_states.len() != PHONES.len() {
            return Err("model is inconsistent (state indices, GMM sizes or variances)".into());
        }
        m.states.iter_mut().for_each(DiagGmm::refresh);
        Ok(self.with_filler())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn topology_and_round_trip() {
        let g = DiagGmm::new(vec![1.0], vec![0.5; DIMS], vec![2.0; DIMS]);
        let m = AcousticModel::flat(&g);
        assert_eq!(m.num_states(), 39 * 3 + 5);
        let sil = &m.phone_states[sil_phone()];
        assert_eq!(m.phone_states[sp_phone()], vec![sil[2]]);
        let back = AcousticModel::from_json(&m.to_json()).unwrap();
        assert_eq!(back, m.clone().with_filler());
        assert_eq!(back.filler.as_ref().unwrap().components(), 39 * 3);
        let mut old = m.clone();
        old.format = 0;
        assert!(
            AcousticModel::from_json(&old.to_json())
                .unwrap_err()
                .contains("format")
        );
        assert!(AcousticModel::from_json("{").is_err());
    }
}
