//! Phonetic decision trees tying context-dependent states (the triphone
//! pass of the MFA 1.x / Kaldi recipe, simplified): each speech phone's
//! state `k` is split by yes/no questions about its left and right
//! neighbours (phone classes), greedily by likelihood gain of one Gaussian
//! per leaf, while both sides keep `min_leaf_frames`, up to `max_leaves`.
//!
//! Contexts are word-internal: a phone at a word edge sees [`BOUNDARY`]
//! there, so a pronunciation's states do not depend on the path taken
//! through the optional silences between words.

// Index loops over parallel arrays (dimensions) read clearer here.
#![allow(clippy::needless_range_loop)]

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

use super::features::DIMS;
use gesture_lexicon::{PHONES, phone_index};

/// The context symbol for "word edge" (after the phones of [`PHONES`]).
pub const BOUNDARY: usize = PHONES.len();

/// Phone classes the trees may ask about, plus every single phone.
const CLASSES: &[&str] = &[
    "AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW",
    "IY IH EH EY AE",
    "UW UH OW AO AA",
    "AH ER",
    "AW AY EY OW OY",
    "IY IH UW UH",
    "AA AE AW AY",
    "UW UH OW AO OY",
    "ER R",
    "B D G K P T",
    "B D G",
    "P T K",
    "F V TH DH S Z SH ZH HH",
    "S Z SH ZH CH JH",
    "CH JH",
    "M N NG",
    "L R",
    "W Y",
    "L R W Y",
    "P B M F V W",
    "TH DH",
    "T D S Z N L",
    "SH ZH CH JH",
    "K G NG",
    "B D G V DH Z ZH JH M N NG L R W Y",
    "sil sp",
];

/// The questions, as bit sets over context symbols (phones and [`BOUNDARY`]).
pub fn questions() -> Vec<u64> {
    let mut q: Vec<u64> = CLASSES
        .iter()
        .map(|c| {
            c.split(' ')
                .filter_map(phone_index)
                .fold(0u64, |m, i| m | (1 << i))
        })
        .collect();
    // Silence or word edge, and each symbol alone.
    q.push(q[q.len() - 1] | (1 << BOUNDARY));
    q.extend((0..=BOUNDARY).map(|i| 1u64 << i));
    q
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum TreeNode {
    /// The tied state.
    Leaf(usize),
    /// Is the left (or right) context in `question`?
    Split {
        right: bool,
        question: u64,
        yes: usize,
        no: usize,
    },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ContextTree {
    /// Root node of each speech phone's state k: `roots[phone][k]`; empty
    /// for the silences, which stay context-independent.
    pub roots: Vec<Vec<usize>>,
    pub nodes: Vec<TreeNode>,
}

impl ContextTree {
    /// The tied state of `phone`'s state `k` between `left` and `right`.
    pub fn state(&self, phone: usize, k: usize, left: usize, right: usize) -> Option<usize> {
        let mut at = *self.roots.get(phone)?.get(k)?;
        loop {
            match self.nodes.get(at)? {
                TreeNode::Leaf(s) => return Some(*s),
                TreeNode::Split {
                    right: r,
                    question,
                    yes,
                    no,
                } => {
                    let c = if *r { right } else { left };
                    at = if question & (1 << c) != 0 { *yes } else { *no };
                }
            }
        }
    }
}

/// One-Gaussian statistics.
#[derive(Debug, Clone, PartialEq)]
pub struct Gauss {
    pub occ: f64,
    pub sum: [f64; DIMS],
    pub sum_sq: [f64; DIMS],
}

impl Default for Gauss {
    fn default() -> Self {
        Self {
            occ: 0.0,
            sum: [0.0; DIMS],
            sum_sq: [0.0; DIMS],
        }
    }
}

impl Gauss {
    pub fn add_frame(&mut self, x: &[f32]) {
        self.occ += 1.0;
        for d in 0..DIMS {
            let v = f64::from(x[d]);
            self.sum[d] += v;
            self.sum_sq[d] += v * v;
        }
    }

    pub fn merge(&mut self, o: &Gauss) {
        self.occ += o.occ;
        for d in 0..DIMS {
            self.sum[d] += o.sum[d];
            self.sum_sq[d] += o.sum_sq[d];
        }
    }

    /// Mean and floored variance.
    pub fn mean_var(&self, floor: &[f64]) -> (Vec<f32>, Vec<f32>) {
        let (mut m, mut v) = (Vec::with_capacity(DIMS), Vec::with_capacity(DIMS));
        for d in 0..DIMS {
            let mean = self.sum[d] / self.occ;
            m.push(mean as f32);
            v.push((self.sum_sq[d] / self.occ - mean * mean).max(floor[d]) as f32);
        }
        (m, v)
    }

    /// Log-likelihood of its frames under their own Gaussian, up to a
    /// constant per frame (which cancels between a node and its children).
    fn loglik(&self, floor: &[f64]) -> f64 {
        if self.occ <= 0.0 {
            return 0.0;
        }
        let mut log_det = 0.0;
        for d in 0..DIMS {
            let mean = self.sum[d] / self.occ;
            log_det += (self.sum_sq[d] / self.occ - mean * mean).max(floor[d]).ln();
        }
        -0.5 * self.occ * log_det
    }
}

/// Statistics by (phone, state k, left, right).
pub type ContextStats = BTreeMap<(usize, usize, usize, usize), Gauss>;

/// One context of a root: (left, right, its frames' statistics).
type Item = (usize, usize, Gauss);

struct Candidate {
    node: usize,
    items: Vec<Item>,
    best: Option<(f64, bool, u64)>,
}

fn pooled(items: &[Item]) -> Gauss {
    let mut g = Gauss::default();
    for (_, _, s) in items {
        g.merge(s);
    }
    g
}

fn best_split(
    items: &[Item],
    questions: &[u64],
    min_occ: f64,
    floor: &[f64],
) -> Option<(f64, bool, u64)> {
    let parent = pooled(items).loglik(floor);
    let mut best: Option<(f64, bool, u64)> = None;
    for right in [false, true] {
        for &q in questions {
            let (mut yes, mut no) = (Gauss::default(), Gauss::default());
            for (l, r, s) in items {
                let c = if right { *r } else { *l };
                if q & (1 << c) != 0 {
                    yes.merge(s);
                } else {
                    no.merge(s);
                }
            }
            if yes.occ < min_occ || no.occ < min_occ {
                continue;
            }
            let gain = yes.loglik(floor) + no.loglik(floor) - parent;
            if best.is_none_or(|b| gain > b.0) {
                best = Some((gain, right, q));
            }
        }
    }
    best
}

/// Grow the trees from `stats`; leaves are numbered from `first_state`.
/// Returns the trees and each leaf's pooled statistics, in leaf order.
pub fn build(
    stats: &ContextStats,
    max_leaves: usize,
    min_leaf_frames: f64,
    floor: &[f64],
    first_state: usize,
) -> (ContextTree, Vec<Gauss>) {
    let questions = questions();
    let mut nodes: Vec<TreeNode> = Vec::new();
    let mut roots = vec![Vec::new(); PHONES.len()];
    let mut open: Vec<Candidate> = Vec::new();
    let mut by_root: BTreeMap<(usize, usize), Vec<Item>> = BTreeMap::new();
    for (&(p, k, l, r), g) in stats {
        by_root.entry((p, k)).or_default().push((l, r, g.clone()));
    }
    for ((p, k), items) in by_root {
        if roots[p].len() <= k {
            roots[p].resize(k + 1, usize::MAX);
        }
        roots[p][k] = nodes.len();
        nodes.push(TreeNode::Leaf(0));
        let best = best_split(&items, &questions, min_leaf_frames, floor);
        open.push(Candidate {
            node: roots[p][k],
            items,
            best,
        });
    }
    while open.len() < max_leaves {
        let pick = (0..open.len())
            // A split must gain something beyond rounding.
            .filter(|&i| open[i].best.is_some_and(|b| b.0 > 1e-6))
            .max_by(|&a, &b| {
                let (ga, gb) = (open[a].best.unwrap().0, open[b].best.unwrap().0);
                ga.total_cmp(&gb).then(b.cmp(&a))
            });
        let Some(i) = pick else { break };
        let c = open.swap_remove(i);
        let (_, right, question) = c.best.expect("picked a split");
        let (yes, no): (Vec<_>, Vec<_>) = c.items.into_iter().partition(|(l, r, _)| {
            let ctx = if right { *r } else { *l };
            question & (1 << ctx) != 0
        });
        let (y, n) = (nodes.len(), nodes.len() + 1);
        nodes.push(TreeNode::Leaf(0));
        nodes.push(TreeNode::Leaf(0));
        nodes[c.node] = TreeNode::Split {
            right,
            question,
            yes: y,
            no: n,
        };
        for (node, items) in [(y, yes), (n, no)] {
            let best = best_split(&items, &questions, min_leaf_frames, floor);
            open.push(Candidate { node, items, best });
        }
    }
    // Number the leaves in node order, so the layout does not depend on the
    // order the splits were made in.
    open.sort_by_key(|c| c.node);
    let mut leaves = Vec::with_capacity(open.len());
    for (i, c) in open.iter().enumerate() {
        nodes[c.node] = TreeNode::Leaf(first_state + i);
        leaves.push(pooled(&c.items));
    }
    (ContextTree { roots, nodes }, leaves)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(v: f32, n: usize) -> Gauss {
        let mut g = Gauss::default();
        for i in 0..n {
            let mut x = [v; DIMS];
            x[0] += (i % 7) as f32 * 0.01;
            g.add_frame(&x);
        }
        g
    }

    #[test]
    fn splits_on_the_context_that_changes_the_sound() {
        let (aa, t, d, s) = (
            phone_index("AA").unwrap(),
            phone_index("T").unwrap(),
            phone_index("D").unwrap(),
            phone_index("S").unwrap(),
        );
        let mut stats = ContextStats::new();
        // AA's state 0 sounds different after a stop than after S; the
        // right context does not matter.
        stats.insert((aa, 0, t, BOUNDARY), frames(1.0, 200));
        stats.insert((aa, 0, d, s), frames(1.0, 200));
        stats.insert((aa, 0, s, BOUNDARY), frames(-1.0, 200));
        stats.insert((aa, 0, s, t), frames(-1.0, 200));
        let floor = [1e-4; DIMS];
        let (tree, leaves) = build(&stats, 10, 100.0, &floor, 7);
        assert_eq!(leaves.len(), 2, "{tree:?}");
        assert_eq!(tree.state(aa, 0, t, s), tree.state(aa, 0, d, BOUNDARY));
        assert_ne!(tree.state(aa, 0, t, s), tree.state(aa, 0, s, s));
        // Unseen contexts still reach a leaf.
        let g = phone_index("G").unwrap();
        assert!(tree.state(aa, 0, g, g).is_some_and(|x| x >= 7));
        // min_leaf_frames stops splitting.
        let (_, one) = build(&stats, 10, 500.0, &floor, 0);
        assert_eq!(one.len(), 1);
    }
}
