//! The evaluation's speech measures (BC, the two-way beat score, the
//! mismatch test) and its intervals and verdicts, as rows, replicates and
//! report sections; shared by the `evaluate` stage and `gesture evaluate`.

use std::collections::BTreeMap;

use gesture_eval::eval::MetricRow;
use gesture_eval::eval::beat_consistency::mean_speeds;
use gesture_eval::eval::bootstrap::interval;
use gesture_eval::eval::mismatch::{
    Agreement, BeatRotations, BeatSequences, mean_angular_speeds, mismatch, speech_envelope,
};
use gesture_eval::eval::plausibility::{self, Reference};
use gesture_eval::eval::score::Sequences;
use gesture_eval::eval::speech::{Onsets, Speech, beat_parts, beat_scores};
use gesture_eval::eval::uncertainty::{Comparison, Replicates, Units};

use crate::stages::eval_data::Render;

/// The beat joints: every evaluated joint but the first (the root).
pub fn beat_joints(joints: &[String]) -> Vec<usize> {
    (1..joints.len()).collect()
}

/// The speech measures of `systems` (natural motion first) on the
/// sequences with speech: rows (with the null baselines as systems
/// `null_shifted` and `null_other_speech`), replicates and the report
/// section. `beats`: each system's beat rotations, in `systems`' order, for
/// the mismatch test (normalised by natural motion's, the first);
/// `mean_speed_of`: the sequences whose per-joint mean speed normalises BC
/// (the training split's natural motion in the pipeline).
pub fn speech_measures(
    systems: &[(String, &Sequences)],
    beats: &[&BeatSequences],
    speech: &Speech,
    units: &Units,
    split: Option<&str>,
    mean_speed_of: &Sequences,
) -> (Vec<MetricRow>, Replicates, String) {
    let (mut rows, mut reps) = (Vec::new(), Replicates::new());
    let mut md = String::from(
        "\n### Speech measures\n\nBC (beat consistency) as the GENEA Leaderboard computes it: \
         librosa's onsets of the 16 kHz speech, motion beats at the local minima (order 7) of \
         each beat joint's speed over its mean speed (kept above 0.10), the Gaussian hit rate \
         with sigma 0.3 s both ways (a2m: for each onset the nearest motion beat; m2a: for \
         each motion beat the nearest onset), 2 s trimmed at both ends. Beat precision / \
         recall: motion beats within 0.1 s of an onset, and onsets within 0.1 s of a motion \
         beat. Null baselines: natural motion against its onsets shifted 1 s (`null_shifted`) \
         and against the next sequence's speech (`null_other_speech`). Mismatch: the share of \
         other sequences' speech that a sequence's own speech beats in agreement with its \
         motion (the beat joints' local angular speeds, logged, against the speech's onset \
         strength; 50%: chance; see the README). Values [95% interval].\n\n\
         | system | BC a2m | BC m2a | beat precision | beat recall | mismatch wins |\n\
         |---|---|---|---|---|---|\n",
    );
    let Some((_, natural)) = systems.first() else {
        return (rows, reps, md);
    };
    let Some(first) = natural.values().next() else {
        return (rows, reps, md);
    };
    let joints = beat_joints(&first.joints);
    let mean_speed = mean_speeds(mean_speed_of.values());
    let onsets = Onsets::default();
    let agreement = Agreement::default();
    let natural_beats = beats.first().copied();
    let mean_angular = mean_angular_speeds(natural_beats.into_iter().flat_map(|b| b.values()));
    let envelopes: BTreeMap<String, Vec<f64>> = natural_beats
        .into_iter()
        .flatten()
        .filter_map(|(k, r)| {
            let s = speech.get(k)?;
            Some((k.clone(), speech_envelope(s, r.frames(), r.fps, &agreement)))
        })
        .collect();
    let cell = |v: Option<f64>, r: Option<&Vec<f64>>| match v {
        None => "-".to_string(),
        Some(v) => match r.and_then(|r| interval(r)) {
            Some(i) => format!("{v:.3} [{:.3}, {:.3}]", i.low, i.high),
            None => format!("{v:.3}"),
        },
    };
    let (mut null_lines, mut note) = (Vec::new(), String::new());
    let mut add =
        |name: &str, beats: &BTreeMap<String, _>, wins: Option<&BTreeMap<String, f64>>| {
            let mut cells = Vec::new();
            for (metric, parts) in beat_parts(beats) {
                let num: f64 = parts.values().map(|p| p.0).sum();
                let den: f64 = parts.values().map(|p| p.1).sum();
                let value = (den > 0.0).then(|| num / den);
                let r = units.ratio(&parts);
                if let Some(v) = value {
                    rows.push(MetricRow::overall(name, split, metric, v, ""));
                }
                cells.push((metric, cell(value, Some(&r))));
                reps.insert((name.to_string(), metric.to_string()), r);
            }
            let get = |m: &str| {
                cells
                    .iter()
                    .find(|(k, _)| *k == m)
                    .map_or("-".to_string(), |(_, c)| c.clone())
            };
            let mism = wins.map_or("-".to_string(), |w| {
                let value = (!w.is_empty()).then(|| w.values().sum::<f64>() / w.len() as f64);
                let r = units.mean(w);
                if let Some(v) = value {
                    rows.push(MetricRow::overall(name, split, "mismatch_win", v, ""));
                }
                let c = cell(value, Some(&r));
                reps.insert((name.to_string(), "mismatch_win".to_string()), r);
                c
            });
            format!(
                "| {name} | {} | {} | {} | {} | {mism} |\n",
                get("bc_a2m"),
                get("bc_m2a"),
                get("beat_precision"),
                get("beat_recall")
            )
        };
    for (k, (name, seqs)) in systems.iter().enumerate() {
        let b = beat_scores(seqs, (speech, &onsets), &joints, &mean_speed, k == 0);
        let empty = BeatSequences::new();
        let m = mismatch(
            beats.get(k).copied().unwrap_or(&empty),
            &envelopes,
            &mean_angular,
            &agreement,
        );
        md += &add(name, &b.own, Some(&m.wins));
        if k == 0 {
            null_lines.push(add("null_shifted", &b.shifted, None));
            null_lines.push(add("null_other_speech", &b.other, None));
            let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
            let mut null = m.null.clone();
            null.sort_by(f64::total_cmp);
            if let (Some(lo), Some(hi)) =
                (null.get(null.len() / 40), null.get(null.len() * 39 / 40))
            {
                note = format!(
                    "\nMismatch agreement on natural motion: own speech {:.3} on average, other \
                     speech {:.3} (2.5-97.5%: {lo:.3} to {hi:.3}, {} pairs): the null distribution.\n",
                    mean(&m.matched),
                    mean(&m.null),
                    m.null.len()
                );
            }
        }
    }
    for l in null_lines {
        md += &l;
    }
    md += &note;
    (rows, reps, md)
}

/// The report's intervals table (every overall value with one) and, per
/// system under test, its verdicts against every other system.
pub fn uncertainty_section(
    rows: &[MetricRow],
    comparisons: &[Comparison],
    replicates: usize,
) -> String {
    let mut systems: Vec<&str> = Vec::new();
    let mut metrics: Vec<&str> = Vec::new();
    for r in rows.iter().filter(|r| r.sequence.is_none()) {
        if !systems.contains(&r.system.as_str()) {
            systems.push(&r.system);
        }
        if !metrics.contains(&r.metric.as_str()) {
            metrics.push(&r.metric);
        }
    }
    let fmt = |v: f64| {
        if v == 0.0 {
            "0".to_string()
        } else if v.abs() >= 0.01 && v.abs() < 1e4 {
            format!("{v:.3}")
        } else {
            format!("{v:.2e}")
        }
    };
    let mut md = format!(
        "\n### Intervals\n\nEach overall value [its 95% percentile bootstrap interval]: {replicates} \
         seeded draws of natural motion's sequences (recordings for CCA), every system on the \
         same draws; for the distances the drawn sequences' frames or windows are pooled anew. \
         No interval with fewer than 5 sequences (or recordings), nor for FGD (raw). A distance \
         between distributions grows when fewer distinct sequences are drawn, so its interval \
         can lie above its value; the verdicts read paired differences, where that bias mostly \
         cancels.\n\n\
         | metric | {} |\n|---|{}\n",
        systems.join(" | "),
        "---|".repeat(systems.len())
    );
    for m in &metrics {
        md += &format!("| {m} |");
        for s in &systems {
            let r = rows
                .iter()
                .find(|r| r.sequence.is_none() && r.system == *s && r.metric == *m);
            md += &match r {
                Some(r) => match r.interval {
                    Some(i) => format!(" {} [{}, {}] |", fmt(r.value), fmt(i.low), fmt(i.high)),
                    None => format!(" {} (no interval) |", fmt(r.value)),
                },
                None => " - |".to_string(),
            };
        }
        md.push('\n');
    }
    let mut by_system: BTreeMap<&str, Vec<&Comparison>> = BTreeMap::new();
    for c in comparisons {
        by_system.entry(&c.system).or_default().push(c);
    }
    for (system, cs) in by_system {
        let mut against: Vec<&str> = Vec::new();
        for c in &cs {
            if !against.contains(&c.against.as_str()) {
                against.push(&c.against);
            }
        }
        md += &format!(
            "\n#### {system} against the others\n\nVerdict at 95% (difference [interval]; for \
             AJ, AA, var_k, L1-div, BC and the beat score the difference of distances to \
             natural motion's value, so negative is closer):\n\n| metric | {} |\n|---|{}\n",
            against.join(" | "),
            "---|".repeat(against.len())
        );
        let mut ms: Vec<&str> = Vec::new();
        for c in &cs {
            if !ms.contains(&c.metric.as_str()) {
                ms.push(&c.metric);
            }
        }
        for m in ms {
            md += &format!("| {m} |");
            for a in &against {
                md += &match cs.iter().find(|c| c.metric == m && c.against == *a) {
                    Some(c) => format!(
                        " {} ({} [{}, {}]) |",
                        c.verdict,
                        fmt(c.difference),
                        fmt(c.interval.low),
                        fmt(c.interval.high)
                    ),
                    None => " - |".to_string(),
                };
            }
            md.push('\n');
        }
    }
    md
}

/// A split's intervals (set on `rows`), its verdicts for `under_test`, and
/// its report section.
pub fn split_uncertainty(
    split: &str,
    rows: &mut [MetricRow],
    reps: &Replicates,
    under_test: &[String],
    replicates: usize,
) -> (String, Vec<Comparison>) {
    gesture_eval::eval::uncertainty::attach(rows, reps);
    let compared = gesture_eval::eval::uncertainty::comparisons(rows, reps, under_test);
    let md = uncertainty_section(rows, &compared, replicates).replacen(
        "### ",
        &format!("### {split}: "),
        1,
    );
    (md, compared)
}

/// The plausibility table ([`gesture_eval::eval::plausibility`]) of
/// `systems` (natural motion first): rows, replicates and the report section.
/// `rotations`: each system's rotations by sequence, for the range rule.
pub fn plausibility_measures(
    systems: &[(String, &Sequences)],
    rotations: &[(String, crate::stages::evaluate_report::Rotations)],
    reference: &Reference,
    units: &Units,
    split: Option<&str>,
) -> (Vec<MetricRow>, Replicates, String) {
    let (mut rows, mut reps) = (Vec::new(), Replicates::new());
    let mut md = format!(
        "\n### Plausibility\n\nShares of frames: jitter (jerk above natural motion's 99th \
         percentile, {:.0} cm/s^3), rotations outside natural motion's range (the training \
         split's in the pipeline; per joint and component, beyond 5% of its width or 0.01 rad), a wrist inside the torso (within \
         {} shoulder widths of the root-neck segment), frozen (stretches of {} s or more with \
         every joint below {} cm/s); still wrists: the share of wrist speeds (each wrist, frame \
         to frame) below 1 cm/s, how often the hands hold still (not a fault). Values [95% \
         interval].\n\n\
         | system | jitter | out of range | hands in torso | frozen | still wrists |\n|---|---|---|---|---|---|\n",
        reference.jerk_p99,
        plausibility::TORSO_RADIUS,
        plausibility::FROZEN_S,
        plausibility::FROZEN_CM_S
    );
    for (name, seqs) in systems {
        let Some(first) = seqs.values().next() else {
            continue;
        };
        let torso = plausibility::Torso::find(&first.joints);
        let rot = rotations.iter().find(|(n, _)| n == name).map(|(_, r)| r);
        let mut parts: BTreeMap<&str, BTreeMap<String, (f64, f64)>> = BTreeMap::new();
        for (stem, p) in seqs.iter() {
            let r = rot
                .and_then(|r| r.get(stem))
                .filter(|(_, d)| *d == reference.range.len())
                .map(|(v, _)| v.as_slice());
            let c = plausibility::counts(p, r, reference, torso);
            let f = c.frames as f64;
            let mut put = |m: &'static str, n: usize, d: f64| {
                parts
                    .entry(m)
                    .or_default()
                    .insert(stem.clone(), (n as f64, d));
            };
            put("plaus_jitter", c.jitter, f);
            if r.is_some() {
                put(
                    "plaus_out_of_range",
                    c.out_of_range,
                    c.rotation_frames as f64,
                );
            }
            if torso.is_some() {
                put("plaus_hands_in_torso", c.in_torso, f);
                put("plaus_still_wrists", c.still_wrists, c.wrist_speeds as f64);
            }
            put("plaus_frozen", c.frozen, f);
        }
        let mut cells = Vec::new();
        for m in [
            "plaus_jitter",
            "plaus_out_of_range",
            "plaus_hands_in_torso",
            "plaus_frozen",
            "plaus_still_wrists",
        ] {
            let Some(p) = parts.get(m) else {
                cells.push("-".to_string());
                continue;
            };
            let (num, den) = p.values().fold((0.0, 0.0), |a, x| (a.0 + x.0, a.1 + x.1));
            let r = units.ratio(p);
            let value = (den > 0.0).then(|| num / den);
            cells.push(match (value, interval(&r)) {
                (Some(v), Some(i)) => format!(
                    "{:.2}% [{:.2}, {:.2}]",
                    100.0 * v,
                    100.0 * i.low,
                    100.0 * i.high
                ),
                (Some(v), None) => format!("{:.2}%", 100.0 * v),
                _ => "-".to_string(),
            });
            if let Some(v) = value {
                rows.push(MetricRow::overall(name, split, m, v, "share of frames"));
            }
            reps.insert((name.clone(), m.to_string()), r);
        }
        md += &format!("| {name} | {} |\n", cells.join(" | "));
    }
    (rows, reps, md)
}

/// One split's systems (natural motion first), their rotations, the
/// training split's rotations and their width.
pub type SplitMotion<'a> = (
    &'a [(String, &'a Sequences)],
    &'a [(String, crate::stages::evaluate_report::Rotations)],
    &'a [&'a [f64]],
    usize,
);

/// The stage's measures beyond the GENEA 2020 set on one split:
/// plausibility (rotation ranges from the training split's exp maps,
/// `width` wide) and the speech measures (BC normalised by the training
/// split's natural motion; the mismatch test on the beat joints the motion
/// table holds, normalised by the split's natural motion); rows,
/// replicates and the report sections.
pub fn beyond_genea(
    (systems, rotations, train_rotations, width): SplitMotion<'_>,
    render: &Render<'_>,
    speech: &Speech,
    units: &Units,
    split: &str,
    train_positions: &Sequences,
) -> (Vec<MetricRow>, Replicates, String) {
    let natural = systems.first().map(|(_, s)| *s);
    let reference = Reference::new(
        natural.into_iter().flat_map(|s| s.values()),
        train_rotations.iter().copied(),
        width,
    );
    let (mut rows, mut reps, md) =
        plausibility_measures(systems, rotations, &reference, units, Some(split));
    // The beat joints (the evaluated joints but the root) among the
    // motion table's joints, whose exp maps are the local rotations.
    let beat_names = &render.joints[1.min(render.joints.len())..];
    let columns: Vec<usize> = (0..render.model_joints.len())
        .filter(|&j| beat_names.contains(&render.model_joints[j]))
        .collect();
    let beats: Vec<BeatSequences> = systems
        .iter()
        .map(|(name, _)| {
            let Some((_, r)) = rotations.iter().find(|(n, _)| n == name) else {
                return BeatSequences::new();
            };
            r.iter()
                .map(|(k, (v, w))| {
                    let select = BeatRotations::select(v, w / 3, &columns, render.fps);
                    (k.clone(), select)
                })
                .collect()
        })
        .collect();
    let beats: Vec<&BeatSequences> = beats.iter().collect();
    let (r, p, speech_md) =
        speech_measures(systems, &beats, speech, units, Some(split), train_positions);
    rows.extend(r);
    reps.extend(p);
    let tag = |m: String| m.replacen("### ", &format!("### {split}: "), 1);
    // Sentences are short (2-6 s on the demo): BC's 2 s trims leave most
    // out, and the mismatch test needs more than a few seconds per sequence.
    let speech_md = speech_md.replacen(
        "Values [95% interval].",
        "Values [95% interval]. Here per sentence: BC's 2 s trims leave sentences under 4 s \
         out, and the agreement of a few seconds of motion with speech is noisy; `gesture \
         evaluate --audio` on whole takes is the measure to quote.",
        1,
    );
    (rows, reps, tag(md) + &tag(speech_md))
}
