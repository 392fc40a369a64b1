//! Boundary accuracy of an alignment against a reference (e.g. the demo
//! corpus's exact Festival TextGrids, or another aligner's output).
//!
//! Phones: the two phone strings of a recording (stress-free, silences
//! left out) are matched by edit distance; every reference boundary that
//! touches a matched phone is compared with the hypothesis's boundary on the
//! same side of the matched phone, each boundary counted once. Words: matched
//! the same way on their labels, start and end of each matched word.

// Index loops over parallel arrays (components x dimensions) read clearer here.
#![allow(clippy::needless_range_loop)]

/// A labelled interval in seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Span {
    pub label: String,
    pub start: f64,
    pub end: f64,
}

/// Absolute boundary errors, in seconds.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct BoundaryErrors {
    pub errors: Vec<f64>,
    /// Reference items with no match in the hypothesis.
    pub unmatched: usize,
    pub reference_items: usize,
}

impl BoundaryErrors {
    pub fn extend(&mut self, other: BoundaryErrors) {
        self.errors.extend(other.errors);
        self.unmatched += other.unmatched;
        self.reference_items += other.reference_items;
    }

    /// Share of boundaries within `tol` seconds (unmatched items count as misses).
    pub fn within(&self, tol: f64) -> f64 {
        let n = self.errors.len() + self.unmatched;
        if n == 0 {
            return 0.0;
        }
        self.errors.iter().filter(|&&e| e <= tol + 1e-9).count() as f64 / n as f64
    }

    pub fn mean_abs(&self) -> f64 {
        if self.errors.is_empty() {
            return f64::NAN;
        }
        self.errors.iter().sum::<f64>() / self.errors.len() as f64
    }
}

/// Pairs (reference index, hypothesis index) of equal labels on a minimum
/// edit-distance path.
fn match_labels(reference: &[&str], hypothesis: &[&str]) -> Vec<(usize, usize)> {
    let (n, m) = (reference.len(), hypothesis.len());
    let mut d = vec![vec![0u32; m + 1]; n + 1];
    for (i, row) in d.iter_mut().enumerate() {
        row[0] = i as u32;
    }
    for j in 0..=m {
        d[0][j] = j as u32;
    }
    for i in 1..=n {
        for j in 1..=m {
            let sub = d[i - 1][j - 1] + u32::from(reference[i - 1] != hypothesis[j - 1]);
            d[i][j] = sub.min(d[i - 1][j] + 1).min(d[i][j - 1] + 1);
        }
    }
    let (mut i, mut j, mut pairs) = (n, m, Vec::new());
    while i > 0 && j > 0 {
        let same = reference[i - 1] == hypothesis[j - 1];
        if d[i][j] == d[i - 1][j - 1] + u32::from(!same) {
            if same {
                pairs.push((i - 1, j - 1));
            }
            i -= 1;
            j -= 1;
        } else if d[i][j] == d[i - 1][j] + 1 {
            i -= 1;
        } else {
            j -= 1;
        }
    }
    pairs.reverse();
    pairs
}

/// Boundary errors of `hypothesis` against `reference` (silence spans of
/// either are ignored by the caller's choice of spans).
pub fn boundary_errors(reference: &[Span], hypothesis: &[Span]) -> BoundaryErrors {
    let r: Vec<&str> = reference.iter().map(|s| s.label.as_str()).collect();
    let h: Vec<&str> = hypothesis.iter().map(|s| s.label.as_str()).collect();
    let pairs = match_labels(&r, &h);
    let mut out = BoundaryErrors {
        reference_items: reference.len(),
        unmatched: reference.len() - pairs.len(),
        ..Default::default()
    };
    for (k, &(i, j)) in pairs.iter().enumerate() {
        out.errors
            .push((reference[i].start - hypothesis[j].start).abs());
        // The end boundary, unless the next reference item starts there and
        // is matched too (its start is that same boundary).
        let next_shares = pairs.get(k + 1).is_some_and(|&(ni, _)| {
            ni == i + 1 && (reference[ni].start - reference[i].end).abs() < 1e-9
        });
        if !next_shares {
            out.errors
                .push((reference[i].end - hypothesis[j].end).abs());
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spans(v: &[(&str, f64, f64)]) -> Vec<Span> {
        v.iter()
            .map(|&(l, s, e)| Span {
                label: l.into(),
                start: s,
                end: e,
            })
            .collect()
    }

    #[test]
    fn counts_each_boundary_once_and_misses() {
        let r = spans(&[("a", 0.0, 0.1), ("b", 0.1, 0.2), ("c", 0.3, 0.4)]);
        let h = spans(&[("a", 0.0, 0.12), ("b", 0.12, 0.2), ("x", 0.3, 0.4)]);
        let e = boundary_errors(&r, &h);
        // a.start, a|b, b.end; c is unmatched.
        assert_eq!(e.errors.len(), 3);
        assert_eq!(e.unmatched, 1);
        assert!((e.mean_abs() - 0.02 / 3.0).abs() < 1e-12);
        assert!((e.within(0.01) - 2.0 / 4.0).abs() < 1e-12);
    }
}
