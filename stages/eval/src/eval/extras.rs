//! The measures the pipeline's evaluation adds to the GENEA ones, per
//! system over a split: the code MSE (a system's DAE code against natural
//! motion's, per frame and code dimension) and the beat-timing score
//! ([`super::beats`]). Accumulated sentence by sentence.

use std::collections::BTreeMap;

use super::MetricRow;
use super::beats::BeatTally;
use super::positions::Positions;
use gesture_core::error::InputError;

#[derive(Debug, Default)]
pub struct Extras {
    /// System -> (sum of squared code errors, values).
    code: BTreeMap<String, (f64, usize)>,
    beats: BTreeMap<String, BeatTally>,
    /// Systems in first-seen order, for the report.
    order: Vec<String>,
    /// Each (system, metric)'s per-sentence (numerator, denominator), for
    /// the bootstrap ([`super::uncertainty`]).
    parts: BTreeMap<(String, String), BTreeMap<String, (f64, f64)>>,
}

impl Extras {
    fn seen(&mut self, system: &str) {
        if !self.order.iter().any(|s| s == system) {
            self.order.push(system.to_string());
        }
    }

    /// One sentence's codes of `system` against natural motion's (same length).
    pub fn add_code(&mut self, system: &str, sentence: &str, code: &[f32], natural: &[f32]) {
        self.seen(system);
        let e = self.code.entry(system.to_string()).or_default();
        let sum: f64 = code
            .iter()
            .zip(natural)
            .map(|(a, b)| f64::from(a - b).powi(2))
            .sum();
        let n = code.len().min(natural.len());
        e.0 += sum;
        e.1 += n;
        self.parts
            .entry((system.to_string(), "code_mse".to_string()))
            .or_default()
            .insert(sentence.to_string(), (sum, n as f64));
    }

    /// The replicates of code MSE and beat timing on `units`' draws.
    pub fn replicates(&self, units: &super::uncertainty::Units) -> super::uncertainty::Replicates {
        self.parts
            .iter()
            .map(|(k, parts)| (k.clone(), units.ratio(parts)))
            .collect()
    }

    /// One sentence of `system` against the recording's beat `onsets`.
    pub fn add_beats(
        &mut self,
        system: &str,
        sentence: &str,
        pos: &Positions,
        start_s: f64,
        onsets: &[f64],
    ) -> Result<(), InputError> {
        self.seen(system);
        let tally = self.beats.entry(system.to_string()).or_default();
        let before = (tally.sum, tally.sentences);
        tally.add(pos, start_s, onsets)?;
        if tally.sentences > before.1 {
            self.parts
                .entry((system.to_string(), "beat_timing".to_string()))
                .or_default()
                .insert(sentence.to_string(), (tally.sum - before.0, 1.0));
        }
        Ok(())
    }

    pub fn code_mse(&self, system: &str) -> Option<f64> {
        self.code
            .get(system)
            .filter(|(_, n)| *n > 0)
            .map(|(s, n)| s / *n as f64)
    }

    pub fn beat_score(&self, system: &str) -> Option<f64> {
        self.beats.get(system).and_then(BeatTally::score)
    }

    /// Metric rows (`code_mse`, `beat_timing`) of every system, over the split.
    pub fn rows(&self, split: &str) -> Vec<MetricRow> {
        let mut out = Vec::new();
        for s in &self.order {
            let row = |metric: &str, value: f64, unit: &str| MetricRow {
                system: s.clone(),
                split: Some(split.to_string()),
                sequence: None,
                metric: metric.to_string(),
                value,
                unit: unit.to_string(),
                interval: None,
            };
            if let Some(v) = self.code_mse(s) {
                out.push(row("code_mse", v, "code units^2"));
            }
            if let Some(v) = self.beat_score(s) {
                out.push(row("beat_timing", v, "rank"));
            }
        }
        out
    }

    /// A markdown table of both measures; empty when there is neither.
    pub fn markdown(&self) -> String {
        if self.code.is_empty() && self.beats.is_empty() {
            return String::new();
        }
        let mut t =
            String::from("| system | code MSE | beat timing | beats |\n|---|---|---|---|\n");
        for s in &self.order {
            let f = |v: Option<f64>| v.map_or("-".to_string(), |v| format!("{v:.4}"));
            let beats = self.beats.get(s).map_or(0, |b| b.beats);
            t.push_str(&format!(
                "| {s} | {} | {} | {beats} |\n",
                f(self.code_mse(s)),
                f(self.beat_score(s))
            ));
        }
        t
    }
}
