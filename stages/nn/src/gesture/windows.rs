//! Windows over sentences, built on the fly: the frames of every sentence
//! stored once, row-major, and for a batch of target frames the `window`
//! step tensors gathered from them (never a materialised copy of every
//! window: 31 times the data). Owns the padding rule at sentence edges.
//!
//! Padding: a window step before a sentence's first frame takes the first
//! frame, one after its last takes the last (edge repetition). Silence
//! features would be the other choice; repeating the edge keeps the audio
//! and text of the sentence's own boundary (its leading or trailing
//! silence, usually) rather than inventing frames.

use std::ops::Range;

use burn::tensor::{Device, Tensor, TensorData};

/// Per-frame rows of many sentences, `width` values each.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Sequences {
    pub width: usize,
    pub values: Vec<f32>,
    /// Each sentence's rows.
    pub sentences: Vec<Range<usize>>,
}

impl Sequences {
    pub fn new(width: usize) -> Self {
        Self {
            width,
            ..Self::default()
        }
    }

    /// Append one sentence of `rows` (row-major, `width` per row).
    pub fn push(&mut self, rows: &[f32]) {
        let start = self.rows();
        self.values.extend_from_slice(rows);
        self.sentences.push(start..self.rows());
    }

    pub fn rows(&self) -> usize {
        self.values.len() / self.width.max(1)
    }

    pub fn row(&self, r: usize) -> &[f32] {
        &self.values[r * self.width..(r + 1) * self.width]
    }

    /// For every row, the rows of its sentence (the window's clamp range).
    pub fn spans(&self) -> Vec<Range<usize>> {
        let mut out = vec![0..0; self.rows()];
        for s in &self.sentences {
            for r in s.clone() {
                out[r] = s.clone();
            }
        }
        out
    }

    /// The window of `window` steps around each of `targets` (rows), as one
    /// `[targets.len(), width]` tensor per step; `spans` from [`Self::spans`].
    pub fn steps(
        &self,
        targets: &[usize],
        spans: &[Range<usize>],
        window: usize,
        device: &Device,
    ) -> Vec<Tensor<2>> {
        let half = window as isize / 2;
        (0..window as isize)
            .map(|k| {
                let mut v = Vec::with_capacity(targets.len() * self.width);
                for &t in targets {
                    let s = &spans[t];
                    let r = (t as isize + k - half).clamp(s.start as isize, s.end as isize - 1);
                    v.extend_from_slice(self.row(r as usize));
                }
                Tensor::from_data(TensorData::new(v, [targets.len(), self.width]), device)
            })
            .collect()
    }

    /// The rows `targets`, row-major.
    pub fn gather_values(&self, targets: &[usize]) -> Vec<f32> {
        let mut v = Vec::with_capacity(targets.len() * self.width);
        for &t in targets {
            v.extend_from_slice(self.row(t));
        }
        v
    }

    /// The rows `targets` as one `[targets.len(), width]` tensor.
    pub fn gather(&self, targets: &[usize], device: &Device) -> Tensor<2> {
        let v = self.gather_values(targets);
        Tensor::from_data(TensorData::new(v, [targets.len(), self.width]), device)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn windows_repeat_the_sentence_edges_and_never_cross_sentences() {
        let mut s = Sequences::new(1);
        s.push(&[0.0, 1.0, 2.0]);
        s.push(&[10.0, 11.0, 12.0, 13.0]);
        let spans = s.spans();
        let device = crate::models::cpu();
        let steps = s.steps(&[0, 4, 6], &spans, 5, &device);
        let col = |k: usize| crate::models::floats(steps[k].clone().into_data());
        // Row 0 (sentence 1's first): 0 0 [0] 1 2; row 4 (11): 10 10 [11] 12 13;
        // row 6 (13): 11 12 [13] 13 13.
        let got: Vec<Vec<f32>> = (0..5).map(col).collect();
        assert_eq!(
            got,
            [
                vec![0.0, 10.0, 11.0],
                vec![0.0, 10.0, 12.0],
                vec![0.0, 11.0, 13.0],
                vec![1.0, 12.0, 13.0],
                vec![2.0, 13.0, 13.0]
            ]
        );
        assert_eq!(s.rows(), 7);
    }
}
