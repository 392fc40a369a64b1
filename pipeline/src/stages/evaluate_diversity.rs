//! The evaluation's diversity across seeds: how far a generative model's
//! samples of one sentence (`[model] samples`: systems `flow`, `flow_s2`,
//! ...) lie from each other, beside how far natural motion of different
//! recordings lies from each other (the spread a sample should not exceed:
//! samples of one utterance wider apart than two different takes are
//! noise, not variety).
//!
//! Measures, per sentence of natural motion, then the mean over sentences
//! with its bootstrap interval on the evaluation's draws:
//! - `seed_spread` (cm): the mean over pairs of samples of their distance,
//!   the mean over frames and joints of the joints' Euclidean distance; for
//!   `natural`, the mean distance from the sentence to every sentence of
//!   the other recordings (in a split of one recording, its other
//!   sentences), over the shorter one's frames;
//! - `seed_l1_div` (cm): EMAGE's L1 diversity turned across seeds: each
//!   coordinate's mean absolute deviation from the samples' mean at that
//!   frame, averaged.
//!
//! Owns these measures; reads the scored sequences only.

use std::collections::BTreeMap;

use gesture_eval::eval::MetricRow;
use gesture_eval::eval::bootstrap::interval;
use gesture_eval::eval::positions::Positions;
use gesture_eval::eval::score::Sequences;
use gesture_eval::eval::uncertainty::{Replicates, Units};
use gesture_nn::gesture::predict::sample_system;

/// Mean joint distance of `a` and `b` over the shorter one's frames, cm.
fn distance(a: &Positions, b: &Positions) -> Option<f64> {
    let n = a.values.len().min(b.values.len());
    let points = n / 3;
    if points == 0 || a.joints != b.joints {
        return None;
    }
    let sum: f64 = a.values[..n]
        .chunks_exact(3)
        .zip(b.values[..n].chunks_exact(3))
        .map(|(p, q)| (0..3).map(|i| (p[i] - q[i]).powi(2)).sum::<f64>().sqrt())
        .sum();
    Some(sum / points as f64)
}

/// Each model that has samples 2.. among `models`, with its samples in order.
fn sampled(models: &BTreeMap<String, Sequences>) -> Vec<(String, Vec<&Sequences>)> {
    let mut out = Vec::new();
    for (name, first) in models {
        let mut samples = vec![first];
        while let Some(s) = models.get(&sample_system(name, samples.len() as u64 + 1)) {
            samples.push(s);
        }
        if samples.len() > 1 {
            out.push((name.clone(), samples));
        }
    }
    out
}

/// (spread, L1-div) of one sentence's samples, cm.
fn across_seeds(samples: &[&Positions]) -> Option<(f64, f64)> {
    let mut pairs = Vec::new();
    for i in 0..samples.len() {
        for j in i + 1..samples.len() {
            pairs.push(distance(samples[i], samples[j])?);
        }
    }
    let n = samples.iter().map(|s| s.values.len()).min()?;
    let k = samples.len() as f64;
    let mut l1 = 0.0;
    for v in 0..n {
        let mean = samples.iter().map(|s| s.values[v]).sum::<f64>() / k;
        l1 += samples
            .iter()
            .map(|s| (s.values[v] - mean).abs())
            .sum::<f64>()
            / k;
    }
    let spread = pairs.iter().sum::<f64>() / pairs.len().max(1) as f64;
    Some((spread, l1 / n.max(1) as f64))
}

/// `value [low, high]`, or the value alone without an interval.
fn cell(value: f64, reps: &[f64]) -> String {
    match interval(reps) {
        Some(i) => format!("{value:.2} [{:.2}, {:.2}]", i.low, i.high),
        None => format!("{value:.2}"),
    }
}

/// The diversity rows, replicates and report section of one split, when
/// some model has samples; `groups`: each sentence's recording.
pub fn diversity(
    models: &BTreeMap<String, Sequences>,
    natural: &Sequences,
    groups: &BTreeMap<String, String>,
    units: &Units,
    split: &str,
) -> (Vec<MetricRow>, Replicates, String) {
    let (mut rows, mut reps) = (Vec::new(), Replicates::new());
    let sampled = sampled(models);
    if sampled.is_empty() {
        return (rows, reps, String::new());
    }
    fn group<'a>(groups: &'a BTreeMap<String, String>, s: &'a String) -> &'a String {
        groups.get(s).unwrap_or(s)
    }
    // Other recordings' sentences; a split of one recording: its other sentences.
    let recordings: std::collections::BTreeSet<&String> =
        natural.keys().map(|s| group(groups, s)).collect();
    let other = |s: &String, t: &String| {
        t != s && (recordings.len() < 2 || group(groups, t) != group(groups, s))
    };
    let mut natural_spread = BTreeMap::new();
    for (s, p) in natural {
        let d: Vec<f64> = natural
            .iter()
            .filter(|(t, _)| other(s, t))
            .filter_map(|(_, q)| distance(p, q))
            .collect();
        if !d.is_empty() {
            natural_spread.insert(s.clone(), d.iter().sum::<f64>() / d.len() as f64);
        }
    }
    let mean = |v: &BTreeMap<String, f64>| v.values().sum::<f64>() / v.len().max(1) as f64;
    let natural_reps = units.mean(&natural_spread);
    let natural_value = mean(&natural_spread);
    let mut md = format!(
        "\n### {split}: Diversity across seeds\n\nA generative model's samples of each sentence \
         (`[model] samples`), per sentence then the mean over sentences [95% interval]: the \
         mean distance between two samples (joints, frame by frame, cm), L1-div across seeds \
         (each coordinate's mean absolute deviation from the samples' mean, cm), and the \
         samples' spread less natural motion's across recordings (each natural sentence's mean \
         distance to the other recordings' sentences, or in a split of one recording its other \
         sentences: {}): above 0, samples of one utterance lie \
         farther apart than different takes.\n\n\
         | system | samples | pairwise distance (cm) | L1-div across seeds (cm) | spread - natural's (cm) |\n\
         |---|---|---|---|---|\n",
        cell(natural_value, &natural_reps)
    );
    rows.push(MetricRow::overall(
        "natural",
        Some(split),
        "seed_spread",
        natural_value,
        "cm",
    ));
    reps.insert(
        ("natural".into(), "seed_spread".into()),
        natural_reps.clone(),
    );
    for (name, samples) in sampled {
        let (mut spread, mut l1) = (BTreeMap::new(), BTreeMap::new());
        for s in natural.keys() {
            let of: Option<Vec<&Positions>> = samples.iter().map(|seqs| seqs.get(s)).collect();
            if let Some((d, l)) = of.and_then(|of| across_seeds(&of)) {
                spread.insert(s.clone(), d);
                l1.insert(s.clone(), l);
            }
        }
        let (spread_reps, l1_reps) = (units.mean(&spread), units.mean(&l1));
        let (spread_value, l1_value) = (mean(&spread), mean(&l1));
        let difference: Vec<f64> = spread_reps
            .iter()
            .zip(&natural_reps)
            .map(|(a, b)| a - b)
            .collect();
        md += &format!(
            "| {name} | {} | {} | {} | {} |\n",
            samples.len(),
            cell(spread_value, &spread_reps),
            cell(l1_value, &l1_reps),
            cell(spread_value - natural_value, &difference)
        );
        rows.push(MetricRow::overall(
            &name,
            Some(split),
            "seed_spread",
            spread_value,
            "cm",
        ));
        rows.push(MetricRow::overall(
            &name,
            Some(split),
            "seed_l1_div",
            l1_value,
            "cm",
        ));
        reps.insert((name.clone(), "seed_spread".into()), spread_reps);
        reps.insert((name.clone(), "seed_l1_div".into()), l1_reps);
    }
    (rows, reps, md)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still(frames: usize, x: f64) -> Positions {
        Positions {
            joints: vec!["a".into()],
            fps: 20.0,
            values: (0..frames).flat_map(|_| [x, 0.0, 0.0]).collect(),
        }
    }

    #[test]
    fn samples_apart_by_a_constant_measure_that_distance() {
        let (a, b, c) = (still(10, 0.0), still(10, 2.0), still(12, 4.0));
        assert_eq!(distance(&a, &b), Some(2.0));
        // Over the shorter one's frames.
        assert_eq!(distance(&a, &c), Some(4.0));
        let (spread, l1) = across_seeds(&[&a, &b, &c]).unwrap();
        assert!((spread - 8.0 / 3.0).abs() < 1e-12, "{spread}");
        // x: 0, 2, 4 about 2 -> 4/3; y and z 0: 4/9 per coordinate.
        assert!((l1 - 4.0 / 9.0).abs() < 1e-12, "{l1}");
        let models = BTreeMap::from([
            (
                "flow".to_string(),
                Sequences::from([("s".to_string(), a.clone())]),
            ),
            (
                "flow_s2".to_string(),
                Sequences::from([("s".to_string(), b)]),
            ),
            ("model".to_string(), Sequences::from([("s".to_string(), a)])),
        ]);
        let found = sampled(&models);
        assert_eq!(found.len(), 1);
        assert_eq!((found[0].0.as_str(), found[0].1.len()), ("flow", 2));
    }
}
