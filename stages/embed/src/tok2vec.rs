//! The `tok2vec` network of spaCy's small English model, forward only:
//! `MultiHashEmbed.v2` (six hash-embedding tables, concatenated, Maxout +
//! LayerNorm) then `MaxoutWindowEncoder.v2` (residual layers of
//! window-of-three Maxout + LayerNorm), as thinc computes them.

use gesture_core::gemm::{Operand, gemm};

/// thinc's LayerNorm adds this to the variance.
const LN_EPS: f32 = 1e-8;

/// One hash-embedding table (`HashEmbed`): rows `E`, seed, attribute column.
#[derive(Debug, Clone)]
pub struct HashEmbed {
    pub rows: usize,
    pub seed: u32,
    /// Row-major (rows x width).
    pub table: Vec<f32>,
}

/// Maxout (`W`: out x pieces x in, `b`: out x pieces) then LayerNorm (`G`, `b`).
#[derive(Debug, Clone)]
pub struct MaxoutNorm {
    pub n_out: usize,
    pub n_pieces: usize,
    pub n_in: usize,
    pub w: Vec<f32>,
    pub b: Vec<f32>,
    pub gain: Vec<f32>,
    pub bias: Vec<f32>,
}

/// `out` (rows x n) += `x` (rows x k) times `w` (n x k, row-major) transposed.
fn sgemm_nt(rows: usize, k: usize, n: usize, x: &[f32], w: &[f32], out: &mut [f32]) {
    gemm(
        rows,
        k,
        n,
        Operand::plain(x, k),
        Operand::transposed(w, k),
        1.0,
        out,
    );
}

/// A sum in eight interleaved lanes, which the compiler vectorises (a plain
/// fold must keep its order); the rounding differs from numpy's pairwise sum
/// by a few ulp.
fn lane_sum(values: impl Iterator<Item = f32>) -> f32 {
    let mut lanes = [0.0f32; 8];
    for (i, v) in values.enumerate() {
        lanes[i % 8] += v;
    }
    lanes.iter().sum()
}

impl MaxoutNorm {
    /// Reorder thinc's (out, piece) rows of `W` and `b` to (piece, out), so
    /// that the pieces of one unit sit `n_out` apart and the max over them
    /// is elementwise over contiguous blocks.
    pub fn piece_major(mut self) -> Self {
        let (no, nn, ni) = (self.n_out, self.n_pieces, self.n_in);
        let mut w = vec![0.0f32; self.w.len()];
        let mut b = vec![0.0f32; self.b.len()];
        for o in 0..no {
            for p in 0..nn {
                let (from, to) = (o * nn + p, p * no + o);
                w[to * ni..(to + 1) * ni].copy_from_slice(&self.w[from * ni..(from + 1) * ni]);
                b[to] = self.b[from];
            }
        }
        self.w = w;
        self.b = b;
        self
    }

    /// `x` (rows x n_in) -> `out` (rows x n_out); `scratch` holds the pieces.
    fn forward(&self, x: &[f32], rows: usize, scratch: &mut Vec<f32>, out: &mut [f32]) {
        let np = self.n_out * self.n_pieces;
        scratch.clear();
        for _ in 0..rows {
            scratch.extend_from_slice(&self.b);
        }
        sgemm_nt(rows, self.n_in, np, x, &self.w, scratch);
        self.finish(scratch, rows, out);
    }

    /// Max over pieces, LayerNorm: pre-activations with the bias `y` (rows x
    /// out*pieces) -> `out` (rows x out).
    fn finish(&self, scratch: &[f32], rows: usize, out: &mut [f32]) {
        let (no, np) = (self.n_out, self.n_out * self.n_pieces);
        for r in 0..rows {
            let y = &scratch[r * np..(r + 1) * np];
            let o = &mut out[r * no..(r + 1) * no];
            // Piece-major rows (see `piece_major`): the max is elementwise.
            o.copy_from_slice(&y[..no]);
            for piece in y[no..].chunks_exact(no) {
                for (a, &b) in o.iter_mut().zip(piece) {
                    *a = a.max(b);
                }
            }
            let n = no as f32;
            let mean = lane_sum(o.iter().copied()) / n;
            let var = lane_sum(o.iter().map(|v| (v - mean) * (v - mean))) / n + LN_EPS;
            let inv = 1.0 / var.sqrt();
            for (j, oj) in o.iter_mut().enumerate() {
                *oj = (*oj - mean) * inv * self.gain[j] + self.bias[j];
            }
        }
    }
}

/// The whole network's weights.
#[derive(Debug, Clone)]
pub struct Tok2Vec {
    pub width: usize,
    /// NORM, PREFIX, SUFFIX, SHAPE, SPACY, IS_SPACE, in that order.
    pub embeds: Vec<HashEmbed>,
    pub mix: MaxoutNorm,
    /// The encoder's residual layers (window 1: input 3 x width).
    pub layers: Vec<MaxoutNorm>,
    /// Per attribute, its hash table through its block of the mixing
    /// Maxout's weights (rows x out*pieces): the mix is linear in the summed
    /// rows, so a token's pre-activation is the sum of 24 of these rows
    /// instead of a 576 x 288 product (a third of the network's work).
    projected: Vec<Vec<f32>>,
}

impl Tok2Vec {
    pub fn new(
        width: usize,
        embeds: Vec<HashEmbed>,
        mix: MaxoutNorm,
        layers: Vec<MaxoutNorm>,
    ) -> Self {
        let np = mix.n_out * mix.n_pieces;
        let projected = embeds
            .iter()
            .enumerate()
            .map(|(c, e)| {
                let block: Vec<f32> = (0..np)
                    .flat_map(|j| {
                        mix.w[j * mix.n_in + c * width..j * mix.n_in + (c + 1) * width]
                            .iter()
                            .copied()
                    })
                    .collect();
                let mut p = vec![0.0f32; e.rows * np];
                sgemm_nt(e.rows, width, np, &e.table, &block, &mut p);
                p
            })
            .collect();
        Tok2Vec {
            width,
            embeds,
            mix,
            layers,
            projected,
        }
    }

    /// `doc.tensor` for tokens with these attribute ids (one row per token).
    pub fn forward(&self, features: &[[u64; 6]]) -> Vec<f32> {
        self.forward_batch(&[features]).pop().unwrap_or_default()
    }

    /// [`Self::forward`] of several docs in one pass, as thinc batches them:
    /// the docs stacked with `depth` zero rows before, between and after
    /// them (`with_array(pad=receptive_field)`). The pad rows evolve through
    /// the layers and the edge tokens see them, but no doc sees another's
    /// tokens (the receptive field is `depth`), so a doc's rows do not
    /// depend on the batch; one GEMM per layer for the whole batch.
    pub fn forward_batch(&self, docs: &[&[[u64; 6]]]) -> Vec<Vec<f32>> {
        let w = self.width;
        let n: usize = docs.iter().map(|d| d.len()).sum();
        let np = self.mix.n_out * self.mix.n_pieces;
        let mut pre: Vec<f32> = Vec::with_capacity(n * np);
        for _ in 0..n {
            pre.extend_from_slice(&self.mix.b);
        }
        for (t, feats) in docs.iter().flat_map(|d| d.iter()).enumerate() {
            let dst = &mut pre[t * np..(t + 1) * np];
            for ((e, p), &id) in self.embeds.iter().zip(&self.projected).zip(feats) {
                for key in super::hash::row_keys(id, e.seed) {
                    let row = key as usize % e.rows;
                    for (d, s) in dst.iter_mut().zip(&p[row * np..(row + 1) * np]) {
                        *d += s;
                    }
                }
            }
        }
        let mut scratch = Vec::new();
        let mut mixed = vec![0.0f32; n * w];
        self.mix.finish(&pre, n, &mut mixed);
        let pad = self.layers.len();
        let rows = pad + docs.iter().map(|d| d.len() + pad).sum::<usize>();
        let mut h = vec![0.0f32; rows * w];
        let mut starts = Vec::with_capacity(docs.len());
        let (mut at, mut from) = (pad, 0);
        for d in docs {
            starts.push(at);
            h[at * w..(at + d.len()) * w].copy_from_slice(&mixed[from * w..(from + d.len()) * w]);
            at += d.len() + pad;
            from += d.len();
        }
        // Distance of each row to the nearest token: layer l (from 1) need
        // only be computed where the layers above still look, within
        // depth - l rows of a token (the last layer: tokens only).
        let mut dist = vec![usize::MAX; rows];
        for (d, &s) in docs.iter().zip(&starts) {
            let from = s.saturating_sub(pad);
            let to_row = (s + d.len() + pad).min(rows);
            for (r, dr) in dist.iter_mut().enumerate().take(to_row).skip(from) {
                let to = if r < s {
                    s - r
                } else {
                    (r + 1).saturating_sub(s + d.len())
                };
                *dr = (*dr).min(to);
            }
        }
        let mut window: Vec<f32> = Vec::with_capacity(rows * 3 * w);
        let mut y = vec![0.0f32; rows * w];
        let mut live: Vec<usize> = Vec::with_capacity(rows);
        for (l, layer) in self.layers.iter().enumerate() {
            live.clear();
            live.extend((0..rows).filter(|&r| dist[r] < pad - l));
            // seq2col(nW=1): [previous, current, next], zeros past the ends.
            window.clear();
            for &r in &live {
                if r > 0 {
                    window.extend_from_slice(&h[(r - 1) * w..r * w]);
                } else {
                    window.extend(std::iter::repeat_n(0.0, w));
                }
                window.extend_from_slice(&h[r * w..(r + 1) * w]);
                if r + 1 < rows {
                    window.extend_from_slice(&h[(r + 1) * w..(r + 2) * w]);
                } else {
                    window.extend(std::iter::repeat_n(0.0, w));
                }
            }
            layer.forward(&window, live.len(), &mut scratch, &mut y);
            for (i, &r) in live.iter().enumerate() {
                for (a, b) in h[r * w..(r + 1) * w].iter_mut().zip(&y[i * w..(i + 1) * w]) {
                    *a += b;
                }
            }
        }
        docs.iter()
            .zip(starts)
            .map(|(d, s)| h[s * w..(s + d.len()) * w].to_vec())
            .collect()
    }
}
