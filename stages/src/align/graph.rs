//! The per-utterance HMM network: optional `sil`, the words (each with its
//! alternative pronunciations), an optional `sp` between words, optional
//! `sil` at the end. Nodes are emitting states in topological order (arcs
//! only go forward, apart from self-loops), so Viterbi is one sweep per frame.

use super::model::{AcousticModel, sil_phone, sp_phone};
use super::tree::BOUNDARY;

/// Probability of taking an optional silence (Kaldi's lexicon silence
/// probability); the graph skips it with the complement.
pub const SILENCE_PROB: f32 = 0.5;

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
}

impl Graph {
    /// Append `slot`'s phone: its states in sequence, with self-loops, each
    /// entered from the node before it unless that node precedes `first`
    /// (the start of the current alternative). Every new node starts and
    /// ends with log probability `start_end`.
    fn push_phone(&mut self, model: &AcousticModel, slot: PhoneSlot, first: usize, start_end: f32) {
        let id = self.slots.len();
        let states = model.states_for(slot.phone, slot.left, slot.right);
        self.slots.push(slot);
        for state in states {
            let n = self.nodes.len();
            let preds = if n > first {
                vec![(n - 1, (1.0 - model.self_loop[self.nodes[n - 1].state]).ln())]
            } else {
                Vec::new()
            };
            self.nodes.push(Node {
                state,
                slot: id,
                preds,
                log_loop: model.self_loop[state].ln(),
                start: start_end,
                end: start_end,
            });
        }
    }
}

/// The network for `words`, each a list of pronunciations (phone indices).
pub fn build(model: &AcousticModel, words: &[Vec<Vec<usize>>]) -> Graph {
    let (sil, sp) = (sil_phone(), sp_phone());
    let mut elements = vec![Element {
        alts: vec![vec![sil]],
        optional: Some(SILENCE_PROB),
        word: None,
    }];
    for (w, prons) in words.iter().enumerate() {
        if w > 0 {
            elements.push(Element {
                alts: vec![vec![sp]],
                optional: Some(SILENCE_PROB),
                word: None,
            });
        }
        elements.push(Element {
            alts: prons.clone(),
            optional: None,
            word: Some(w),
        });
    }
    elements.push(Element {
        alts: vec![vec![sil]],
        optional: Some(SILENCE_PROB),
        word: None,
    });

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
                    let exit = (1.0 - model.self_loop[g.nodes[last].state]).ln();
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
        };
        g.push_phone(model, slot, first, 0.0);
        spans.push((first, g.nodes.len() - 1));
    }
    let enter = -(spans.len() as f32).ln();
    for &(first, _) in &spans {
        for &(_, last) in &spans {
            let exit = (1.0 - model.self_loop[g.nodes[last].state]).ln();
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
        let g = build(&m, &[vec![vec![0, 1]], vec![vec![2], vec![3, 4]]]);
        // sil(5) + 6 + sp(1) + 3 + 6 + sil(5)
        assert_eq!(g.nodes.len(), 26);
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
        assert_eq!(ends, vec![14, 20, 25]);
        // Word 1's first pronunciation is entered from word 0 or from sp.
        let preds: Vec<usize> = g.nodes[12].preds.iter().map(|p| p.0).collect();
        assert_eq!(preds, vec![11, 10]);
        assert!(
            g.nodes
                .iter()
                .all(|n| n.preds.iter().all(|&(p, _)| p < g.nodes.len()))
        );
    }
}
