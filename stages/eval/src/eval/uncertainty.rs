//! Intervals on every overall measure and verdicts between systems: the
//! bootstrap replicates of each (system, metric), drawn over natural
//! motion's sequences ([`Units`]), attached to the `metrics` rows, and the
//! paired comparisons of the systems under test against every other.
//!
//! Per measure, what one draw recomputes (its weights are each sequence's
//! multiplicity): AJ, AA, var_k and the per-sequence scores the weighted
//! mean of the sequences' values; CCA the same over its groups (recordings
//! in the pipeline), with draws of its own; L1-div and BC the ratio of the
//! weighted sums their formulas pool; the Hellinger distance the histograms
//! of the drawn sequences; FD_g, FD_k and the FGD the moments of the drawn
//! sequences' frames, differences or windows ([`super::bootstrap::Moments`]).
//! The raw-space FGD (a diagnostic of the encoder, cubic in windows per
//! draw) gets none.
//!
//! Owns the replicates of each measure and their reading. Must not read files.

use std::collections::BTreeMap;

use super::MetricRow;
use super::bootstrap::{Better, Draws, Interval, Moments, compare, frechet_replicates, interval};
use super::fgd::{FgdModel, scoring_stride, windows};
use super::kinematics::hellinger;
use super::score::{ScoreParams, Sequences, compared_histogram, sequence_histograms};
use gesture_core::error::InputError;
use rayon::prelude::*;

/// Replicates by (system, metric).
pub type Replicates = BTreeMap<(String, String), Vec<f64>>;

/// The resampled units (natural motion's sequences, in order) and the draws.
pub struct Units {
    pub names: Vec<String>,
    pub draws: Draws,
}

impl Units {
    pub fn new(names: Vec<String>, replicates: usize, seed: u64) -> Self {
        let draws = Draws::new(names.len(), replicates, seed);
        Self { names, draws }
    }

    /// The weighted mean of per-unit values (units without a value weigh 0).
    pub fn mean(&self, values: &BTreeMap<String, f64>) -> Vec<f64> {
        let parts: BTreeMap<String, (f64, f64)> =
            values.iter().map(|(k, v)| (k.clone(), (*v, 1.0))).collect();
        self.ratio(&parts)
    }

    /// `sum w num / sum w den` over per-unit (num, den) pairs.
    pub fn ratio(&self, parts: &BTreeMap<String, (f64, f64)>) -> Vec<f64> {
        let (num, den): (Vec<f64>, Vec<f64>) = self
            .names
            .iter()
            .map(|n| parts.get(n).copied().unwrap_or((0.0, 0.0)))
            .unzip();
        self.draws
            .replicate(|w| super::bootstrap::ratio(&num, &den, w))
    }
}

/// The metric's better direction, for the verdicts; None: not compared.
pub fn direction(metric: &str) -> Option<Better> {
    Some(match metric {
        "aj" | "aa" | "var_k" | "l1_div" | "bc_a2m" | "bc_m2a" | "beat_precision"
        | "beat_recall" => Better::CloserToNatural,
        "hellinger_speed" | "hellinger_speed_genea2020" | "fgd" | "fd_g" | "fd_k" | "code_mse" => {
            Better::Lower
        }
        "cca" | "beat_timing" | "mismatch_win" => Better::Higher,
        m if m.starts_with("plaus_") => Better::CloserToNatural,
        _ => return None,
    })
}

/// The replicates of the GENEA measures [`super::score::score`] reports
/// (AJ, AA, CCA, Hellinger, FGD), on the same draws for every system;
/// `scored`: the score's rows (CCA's per-group values are read there).
#[allow(clippy::too_many_arguments)]
pub fn score_replicates(
    units: &Units,
    scored: &[MetricRow],
    natural: &Sequences,
    systems: &[(String, &Sequences)],
    groups: &BTreeMap<String, String>,
    p: &ScoreParams,
    encoder: Option<&FgdModel>,
    seed: u64,
) -> Result<Replicates, InputError> {
    let mut out = Replicates::new();
    let joints = natural
        .values()
        .next()
        .map(|s| s.joints.clone())
        .unwrap_or_default();
    // CCA's groups: those of natural motion's sequences, drawn on their own.
    let mut group_names: Vec<String> = natural
        .keys()
        .map(|s| groups.get(s).cloned().unwrap_or_else(|| s.clone()))
        .collect();
    group_names.sort();
    group_names.dedup();
    let group_units = Units::new(group_names, units.draws.weights.len(), seed.wrapping_add(1));
    let histograms = |s: &Sequences| -> Vec<Option<Vec<Vec<f64>>>> {
        units
            .names
            .par_iter()
            .map(|n| s.get(n).map(|seq| sequence_histograms(seq, p.max_speed)))
            .collect()
    };
    let natural_h = histograms(natural);
    let pooled = |h: &[Option<Vec<Vec<f64>>>], w: &[f64]| -> Option<Vec<Vec<f64>>> {
        let mut acc: Option<Vec<Vec<f64>>> = None;
        for (hist, &x) in h.iter().zip(w) {
            let (Some(hist), true) = (hist, x > 0.0) else {
                continue;
            };
            let a = acc.get_or_insert_with(|| vec![vec![0.0; hist[0].len()]; hist.len()]);
            for (aj, hj) in a.iter_mut().zip(hist) {
                for (b, c) in aj.iter_mut().zip(hj) {
                    *b += x * c;
                }
            }
        }
        acc
    };
    for (name, seqs) in systems {
        let key = |m: &str| (name.clone(), m.to_string());
        let per = |metric: &str, f: fn(&super::positions::Positions, usize) -> Vec<f64>| {
            let v: BTreeMap<String, f64> = seqs
                .iter()
                .map(|(k, s)| {
                    let d = f(s, if metric == "aj" { 3 } else { 2 });
                    (k.clone(), d.iter().sum::<f64>() / d.len().max(1) as f64)
                })
                .collect();
            units.mean(&v)
        };
        out.insert(
            key("aj"),
            per("aj", super::kinematics::mean_derivative_norm),
        );
        out.insert(
            key("aa"),
            per("aa", super::kinematics::mean_derivative_norm),
        );
        let own_h = histograms(seqs);
        let hell = units.draws.replicate(|w| {
            let a = compared_histogram(&pooled(&natural_h, w)?, &joints, p).ok()?;
            let b = compared_histogram(&pooled(&own_h, w)?, &joints, p).ok()?;
            hellinger(&a, &b)
        });
        out.insert(key(super::score::hellinger_metric(p)), hell);
        // CCA per group, as the score computed it (its per-group rows).
        let cca: BTreeMap<String, f64> = scored
            .iter()
            .filter(|r| r.system == *name && r.metric == "cca")
            .filter_map(|r| Some((r.sequence.clone()?, r.value)))
            .collect();
        out.insert(key("cca"), group_units.mean(&cca));
    }
    if let Some(model) = encoder {
        let embed = |s: &Sequences| -> Result<Vec<Vec<f64>>, InputError> {
            let stride = scoring_stride(model.config.window, p.fgd_stride);
            units
                .names
                .iter()
                .map(|n| match s.get(n) {
                    Some(seq) => {
                        let w = windows([seq], model.config.window, stride);
                        if w.is_empty() {
                            return Ok(Vec::new());
                        }
                        model.embed(&model.normalise(&w))
                    }
                    None => Ok(Vec::new()),
                })
                .collect()
        };
        let dim = model.config.feature;
        let natural_m = Moments::new(&embed(natural)?, dim);
        // Natural motion against itself is 0 by definition: not drawn.
        let others: Vec<&(String, &Sequences)> = systems
            .iter()
            .filter(|(_, s)| !std::ptr::eq(*s, natural))
            .collect();
        let moments: Vec<Moments> = others
            .iter()
            .map(|(_, s)| embed(s).map(|e| Moments::new(&e, dim)))
            .collect::<Result<_, _>>()?;
        let refs: Vec<&Moments> = moments.iter().collect();
        let reps = frechet_replicates(&units.draws, &natural_m, &refs);
        for (name, seqs) in systems {
            let col: Vec<f64> = match others.iter().position(|(n, _)| n == name) {
                Some(k) => reps.iter().map(|r| r[k]).collect(),
                None if std::ptr::eq(*seqs, natural) => vec![0.0; reps.len()],
                None => continue,
            };
            out.insert((name.clone(), "fgd".into()), col);
        }
    }
    Ok(out)
}

/// Set each overall row's interval from its replicates.
pub fn attach(rows: &mut [MetricRow], reps: &Replicates) {
    for r in rows.iter_mut().filter(|r| r.sequence.is_none()) {
        if let Some(v) = reps.get(&(r.system.clone(), r.metric.clone())) {
            r.interval = interval(v);
        }
    }
}

/// One system against another on one measure.
#[derive(Debug, Clone, PartialEq)]
pub struct Comparison {
    pub system: String,
    pub against: String,
    pub metric: String,
    /// The point difference (system - against; for measures read as
    /// closeness to natural motion, |system - natural| - |against - natural|).
    pub difference: f64,
    pub interval: Interval,
    pub verdict: &'static str,
}

/// Every system in `under_test` against every other system (natural
/// motion included), on each measure with a direction and replicates.
pub fn comparisons(
    rows: &[MetricRow],
    reps: &Replicates,
    under_test: &[String],
) -> Vec<Comparison> {
    let point = |s: &str, m: &str| {
        rows.iter()
            .find(|r| r.sequence.is_none() && r.system == s && r.metric == m)
            .map(|r| r.value)
    };
    let systems: Vec<String> = {
        let mut v: Vec<String> = Vec::new();
        for r in rows {
            if !v.contains(&r.system) {
                v.push(r.system.clone());
            }
        }
        v
    };
    let mut out = Vec::new();
    for a in under_test {
        for b in systems.iter().filter(|b| *b != a) {
            for ((s, metric), ra) in reps.iter().filter(|((s, _), _)| s == a) {
                let (Some(better), Some(rb)) =
                    (direction(metric), reps.get(&(b.clone(), metric.clone())))
                else {
                    continue;
                };
                let rn = reps.get(&("natural".to_string(), metric.clone()));
                let (Some(pa), Some(pb)) = (point(s, metric), point(b, metric)) else {
                    continue;
                };
                let Some((_, i, v)) = compare(ra, rb, rn.map(Vec::as_slice), better) else {
                    continue;
                };
                let difference = match (better, point("natural", metric)) {
                    (Better::CloserToNatural, Some(n)) => (pa - n).abs() - (pb - n).abs(),
                    _ => pa - pb,
                };
                out.push(Comparison {
                    system: a.clone(),
                    against: b.clone(),
                    metric: metric.clone(),
                    difference,
                    interval: i,
                    verdict: v.as_str(),
                });
            }
        }
    }
    out
}
