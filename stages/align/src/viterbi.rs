//! Exact Viterbi through an utterance [`Graph`], in log probabilities.

use super::features::DIMS;
use super::graph::Graph;
use super::model::AcousticModel;

/// The best path: the node of every frame, and its log-likelihood.
#[derive(Debug, Clone, PartialEq)]
pub struct Path {
    pub nodes: Vec<usize>,
    pub log_lik: f64,
}

/// Log-likelihood of every frame under every state the graph uses:
/// `(per-state column of each node, frames x used states)`.
fn emissions(graph: &Graph, model: &AcousticModel, feats: &[f32]) -> (Vec<usize>, Vec<f32>) {
    let mut local = vec![usize::MAX; model.num_states() + 1];
    let mut used = Vec::new();
    for n in &graph.nodes {
        if local[n.state] == usize::MAX {
            local[n.state] = used.len();
            used.push(n.state);
        }
    }
    let frames = feats.len() / DIMS;
    let mut out = Vec::with_capacity(frames * used.len());
    let mut scratch = Vec::new();
    for t in 0..frames {
        let x = &feats[t * DIMS..(t + 1) * DIMS];
        out.extend(used.iter().map(|&s| model.gmm(s).loglik(x, &mut scratch)));
    }
    let columns = graph.nodes.iter().map(|n| local[n.state]).collect();
    (columns, out)
}

/// The most likely path through `graph` for `feats` (`frames x DIMS`); None
/// when no path fits (fewer frames than the graph's shortest path).
pub fn viterbi(graph: &Graph, model: &AcousticModel, feats: &[f32]) -> Option<Path> {
    let frames = feats.len() / DIMS;
    let n = graph.nodes.len();
    if frames == 0 || n == 0 || frames < graph.min_frames {
        return None;
    }
    let (columns, emis) = emissions(graph, model, feats);
    let width = emis.len() / frames;
    let mut back = vec![u32::MAX; frames * n];
    let mut prev: Vec<f32> = (0..n)
        .map(|i| graph.nodes[i].start + emis[columns[i]])
        .collect();
    let mut cur = vec![f32::NEG_INFINITY; n];
    for i in 0..n {
        if prev[i].is_finite() {
            back[i] = i as u32;
        }
    }
    for t in 1..frames {
        let e = &emis[t * width..(t + 1) * width];
        let b = &mut back[t * n..(t + 1) * n];
        for (i, node) in graph.nodes.iter().enumerate() {
            let mut best = prev[i] + node.log_loop;
            let mut arg = i;
            for &(p, lp) in &node.preds {
                let s = prev[p] + lp;
                if s > best {
                    best = s;
                    arg = p;
                }
            }
            cur[i] = best + e[columns[i]];
            b[i] = if best.is_finite() {
                arg as u32
            } else {
                u32::MAX
            };
        }
        std::mem::swap(&mut prev, &mut cur);
    }
    let (last, score) = (0..n)
        .map(|i| (i, prev[i] + graph.nodes[i].end))
        .filter(|(_, s)| s.is_finite())
        .max_by(|a, b| a.1.total_cmp(&b.1).then(b.0.cmp(&a.0)))?;
    let mut nodes = vec![0; frames];
    let mut at = last;
    for t in (0..frames).rev() {
        nodes[t] = at;
        let from = back[t * n + at];
        if from == u32::MAX {
            return None;
        }
        at = from as usize;
    }
    Some(Path {
        nodes,
        log_lik: f64::from(score),
    })
}

#[cfg(test)]
mod tests {
    use super::super::gmm::DiagGmm;
    use super::super::graph::build;
    use super::super::model::sil_phone;
    use super::*;

    /// A model whose states each emit a distinct constant vector.
    fn model() -> AcousticModel {
        let mut m = AcousticModel::flat(&DiagGmm::new(vec![1.0], vec![0.0; DIMS], vec![1.0; DIMS]));
        for (s, g) in m.states.iter_mut().enumerate() {
            *g = DiagGmm::new(vec![1.0], vec![s as f32; DIMS], vec![0.1; DIMS]);
        }
        m
    }

    #[test]
    fn recovers_the_generating_path() {
        let m = model();
        let sil = &m.phone_states[sil_phone()];
        let (a, b) = (&m.phone_states[0], &m.phone_states[5]);
        // 4 frames of each sil state, 3 of each of word 0's phone 0, 2 of phone 5 (word 1).
        let mut seq = Vec::new();
        for &s in sil {
            seq.extend([s; 4]);
        }
        for &s in a {
            seq.extend([s; 3]);
        }
        for &s in b {
            seq.extend([s; 2]);
        }
        let feats: Vec<f32> = seq.iter().flat_map(|&s| [s as f32; DIMS]).collect();
        let g = build(&m, &[vec![vec![0]], vec![vec![7], vec![5]]], false);
        let p = viterbi(&g, &m, &feats).unwrap();
        let states: Vec<usize> = p.nodes.iter().map(|&i| g.nodes[i].state).collect();
        assert_eq!(states, seq);
        // The second word took its second pronunciation.
        let last = &g.slots[g.nodes[*p.nodes.last().unwrap()].slot];
        assert_eq!((last.phone, last.word), (5, Some(1)));
    }

    #[test]
    fn too_few_frames_is_none() {
        let m = model();
        let g = build(&m, &[vec![vec![0, 1, 2]]], false);
        assert!(viterbi(&g, &m, &vec![0.0; 8 * DIMS]).is_none());
        assert!(viterbi(&g, &m, &vec![0.0; 9 * DIMS]).is_some());
    }
}
