//! The per-utterance HMM network: optional `sil`, the words (each with its
//! alternative pronunciations), between words an optional pause (`sp`, one
//! state, or `sil`, five: a long pause inside a sentence gets the same
//! silence model as the ends of the utterance, onset and offset states
//! included) and an optional filler loop, optional `sil` at the end.
//!
//! The filler ([`FILLER_PROB`]) is a garbage model: one state whose output
//! density pools every speech state's Gaussians
//! ([`AcousticModel::filler`]), so untranscribed speech (an "um", a
//! repeated word, a word the transcript leaves out) goes there instead of
//! stretching its neighbours; a transcribed word fits its own phones better
//! and keeps its frames. Alignment graphs have fillers, training graphs do
//! not (see [`build`]). Nodes are emitting states in topological order (arcs
//! only go forward, apart from self-loops), so Viterbi is one sweep per frame.

use super::model::{AcousticModel, sil_phone, sp_phone};
use super::tree::BOUNDARY;

/// Probability of taking an optional silence (Kaldi's lexicon silence
/// probability); the graph skips it with the complement.
pub const SILENCE_PROB: f32 = 0.5;

/// Probability of untranscribed speech (the filler) between two words.
pub const FILLER_PROB: f32 = 0.05;

/// One phone occurrence in the graph.
#[derive(Debug, Clone, PartialEq)]
pub struct PhoneSlot {
    pub phone: usize,
    /// Word it belongs to; None for silences.
    pub word: Option<usize>,
    /// Which of the word's pronunciations, and the position in it.
    pub pron: usize,
    pub position: usize,
    /// Neighbouring phones within the word ([`BOUNDARY`] at its edges).
    pub left: usize,
    pub right: usize,
    /// Part of the filler loop (untranscribed speech); `word` is None.
    pub filler: bool,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Node {
    pub state: usize,
    pub slot: usize,
    /// (predecessor node, log transition probability), excluding the self-loop.
    pub preds: Vec<(usize, f32)>,
    pub log_loop: f32,
    /// Log probability of starting / ending in this node (-inf: cannot).
    pub start: f32,
    pub end: f32,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Graph {
    pub nodes: Vec<Node>,
    pub slots: Vec<PhoneSlot>,
    /// Fewest frames any path needs.
    pub min_frames: usize,
}

struct Element {
    alts: Vec<Vec<usize>>,
    /// Some(p): optional, taken with probability p.
    optional: Option<f32>,
    word: Option<usize>,
    /// The filler (one garbage state; `alts` is empty).
    filler: bool,
}

impl Element {
    fn silence(alts: Vec<Vec<usize>>) -> Self {
        Self {
            alts,
            optional: Some(SILENCE_PROB),
            word: None,
            filler: false,
        }
    }

    fn filler() -> Self {
        Self {
            alts: vec![vec![sp_phone()]],
            optional: Some(FILLER_PROB),
            word: None,
            filler: true,
        }
    }
}

impl Graph {
    /// Append `slot`'s phone: its states in sequence, with self-loops, each
    /// entered from the node before it unless that node precedes `first`
    /// (the start of the current alternative). Every new node starts and
    /// ends with log probability `start_end`.
    fn push_phone(&mut self, model: &AcousticModel, slot: PhoneSlot, first: usize, start_end: f32) {
        let id = self.slots.len();
        let states = if slot.filler {
            vec![model.filler_state()]
        } else {
            model.states_for(slot.phone, slot.left, slot.right)
        };
        self.slots.push(slot);
        for state in states {
            let n = self.nodes.len();
            let preds = if n > first {
                vec![(
                    n - 1,
                    (1.0 - model.self_loop_of(self.nodes[n - 1].state)).ln(),
                )]
            } else {
                Vec::new()
            };
            self.nodes.push(Node {
                state,
                slot: id,
                preds,
                log_loop: model.self_loop_of(state).ln(),
                start: start_end,
                end: start_end,
            });
        }
    }
}

/// The network for `words`, each a list of pronunciations (phone indices),
/// with a filler between words when `fillers` is set and the model has one
/// (alignment; training leaves them out, so that untranscribed speech
/// cannot teach the phones it is not).
pub fn build(model: &AcousticModel, words: &[Vec<Vec<usize>>], fillers: bool) -> Graph {
    let (sil, sp) = (sil_phone(), sp_phone());
    let fillers = fillers && model.filler.is_some();
    let mut elements = vec![Element::silence(vec![vec![sil]])];
    for (w, prons) in words.iter().enumerate() {
        if w > 0 {
            elements.push(Element::silence(vec![vec![sp], vec![sil]]));
            if fillers {
                elements.push(Element::filler());
            }
        }
        elements.push(Element {
            alts: prons.clone(),
            optional: None,
            word: Some(w),
            filler: false,
        });
    }
    elements.push(Element::silence(vec![vec![sil]]));

    let mut g = Graph {
        nodes: Vec::new(),
        slots: Vec::new(),
        min_frames: 0,
    };
    // (first node, last node) of each alternative of each element.
    let mut spans: Vec<Vec<(usize, usize)>> = Vec::new();
    for e in &elements {
        let mut alt_spans = Vec::new();
        for (pron, alt) in e.alts.iter().enumerate() {
            let first = g.nodes.len();
            for (position, &phone) in alt.iter().enumerate() {
                let at = |i: Option<usize>| i.and_then(|i| alt.get(i)).copied().unwrap_or(BOUNDARY);
                g.push_phone(
                    model,
                    PhoneSlot {
                        phone,
                        word: e.word,
                        pron,
                        position,
                        left: at(position.checked_sub(1)),
                        right: at(Some(position + 1)),
                        filler: e.filler,
                    },
                    first,
                    f32::NEG_INFINITY,
                );
            }
            alt_spans.push((first, g.nodes.len() - 1));
        }
        spans.push(alt_spans);
    }
    let take = |e: &Element| e.optional.map_or(0.0, f32::ln);
    let skip = |e: &Element| e.optional.map_or(f32::NEG_INFINITY, |p| (1.0 - p).ln());
    for k in 0..elements.len() {
        for &(first, _) in &spans[k] {
            let mut weight = take(&elements[k]);
            let mut reached_start = true;
            for j in (0..k).rev() {
                for &(_, last) in &spans[j] {
                    let exit = (1.0 - model.self_loop_of(g.nodes[last].state)).ln();
                    g.nodes[first].preds.push((last, exit + weight));
                }
                if elements[j].optional.is_none() {
                    reached_start = false;
                    break;
                }
                weight += skip(&elements[j]);
            }
            if reached_start {
                g.nodes[first].start = weight;
            }
        }
        let after: f32 = elements[k + 1..].iter().map(skip).sum();
        if after.is_finite() {
            for &(_, last) in &spans[k] {
                g.nodes[last].end = after;
            }
        }
    }
    g.min_frames = words
        .iter()
        .map(|prons| {
            prons
                .iter()
                .map(|p| p.iter().map(|&ph| model.phone_states[ph].len()).sum())
                .min()
                .unwrap_or(0)
        })
        .sum();
    g
}

/// A free phone loop: any phone (silences included) may follow any other.
/// Its best path is the best any transcript could do, so the gap between it
/// and the forced alignment's score measures how badly the transcript fits.
pub fn phone_loop(model: &AcousticModel) -> Graph {
    let mut g = Graph {
        nodes: Vec::new(),
        slots: Vec::new(),
        min_frames: 1,
    };
    let mut spans = Vec::new();
    for phone in 0..model.phone_states.len() {
        let first = g.nodes.len();
        let slot = PhoneSlot {
            phone,
            word: None,
            pron: 0,
            position: 0,
            left: BOUNDARY,
            right: BOUNDARY,
            filler: false,
        };
        g.push_phone(model, slot, first, 0.0);
        spans.push((first, g.nodes.len() - 1));
    }
    let enter = -(spans.len() as f32).ln();
    for &(first, _) in &spans {
        for &(_, last) in &spans {
            let exit = (1.0 - model.self_loop_of(g.nodes[last].state)).ln();
            g.nodes[first].preds.push((last, exit + enter));
        }
    }
    g
}

#[cfg(test)]
mod tests {
    use super::super::features::DIMS;
    use super::super::gmm::DiagGmm;
    use super::*;

    #[test]
    fn optional_silences_and_alternatives() {
        let m = AcousticModel::flat(&DiagGmm::new(vec![1.0], vec![0.0; DIMS], vec![1.0; DIMS]));
        // Word 0: one 2-phone pronunciation; word 1: two pronunciations.
        let g = build(&m, &[vec![vec![0, 1]], vec![vec![2], vec![3, 4]]], false);
        // sil(5) + 6 + (sp(1) | sil(5)) + 3 + 6 + sil(5)
        assert_eq!(g.nodes.len(), 31);
        assert_eq!(g.min_frames, 6 + 3);
        // Starts: the leading sil, or word 0 with the sil skipped.
        let starts: Vec<usize> = (0..g.nodes.len())
            .filter(|&i| g.nodes[i].start.is_finite())
            .collect();
        assert_eq!(starts, vec![0, 5]);
        // Ends: the trailing sil, or either pronunciation of word 1.
        let ends: Vec<usize> = (0..g.nodes.len())
            .filter(|&i| g.nodes[i].end.is_finite())
            .collect();
        assert_eq!(ends, vec![19, 25, 30]);
        // Word 1's first pronunciation is entered from sp, from the long
        // pause or straight from word 0.
        let preds: Vec<usize> = g.nodes[17].preds.iter().map(|p| p.0).collect();
        assert_eq!(preds, vec![11, 16, 10]);
        // With a filler: one more node between the words, the filler state,
        // entered from word 0 or a pause and left for word 1.
        let m = m.with_filler();
        let g = build(&m, &[vec![vec![0, 1]], vec![vec![2], vec![3, 4]]], true);
        assert_eq!(g.nodes.len(), 32);
        let filler = &g.nodes[17];
        assert_eq!(filler.state, m.filler_state());
        assert!(g.slots[filler.slot].filler);
        let preds: Vec<usize> = filler.preds.iter().map(|p| p.0).collect();
        assert_eq!(preds, vec![11, 16, 10]);
        assert!(g.nodes[18].preds.iter().any(|p| p.0 == 17));
        assert!(
            g.nodes
                .iter()
                .all(|n| n.preds.iter().all(|&(p, _)| p < g.nodes.len()))
        );
    }
}
