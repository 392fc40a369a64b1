//! The evaluation's report pieces, shared by the `evaluate` stage and the
//! `gesture evaluate` command: the markdown text, the plots, the preview
//! animations and the headline summary.

use std::collections::BTreeMap;

use gesture_eval::eval::MetricRow;
use gesture_eval::eval::bootstrap::{Moments, frechet_replicates};
use gesture_eval::eval::fgd::{FgdModel, scoring_stride};
use gesture_eval::eval::leaderboard::{differences, fd_g, fd_k, l1_div, var_k};
use gesture_eval::eval::plots as plot;
use gesture_eval::eval::score::{Scored, Sequences, report_table};
use gesture_eval::eval::uncertainty::{Replicates, Units};

/// The report's text: the table, the notes on the measures, what was left out.
/// `fgd_stride`: the FGD windows' stride as configured (0: half a window).
pub fn report(
    title: &str,
    header: &str,
    scored: &Scored,
    encoder: Option<&FgdModel>,
    fgd_stride: usize,
) -> String {
    let mut r = format!(
        "# {title}\n\nGENEA numerical measures (positions in cm, hip-centred). AJ, AA, CCA: \
         mean +- population std over sequences; Hellinger: distance of the wrists' speed \
         histogram (1 cm/s bins) to natural motion's.\n\n{header}\n\n"
    );
    r.push_str(&report_table(&scored.systems));
    if let Some(m) = encoder {
        r.push_str(&format!(
            "\nFGD: Frechet distance of the embeddings of {}-frame windows (every {} frames) \
             by this build's FGD encoder, trained on the training split's natural motion; \
             FGD (raw): the same distance between the flattened normalised windows. These \
             values compare systems scored with the same encoder only: the published GENEA \
             FGD tables came from an encoder whose weights were never released, so they are \
             not comparable with these.\n",
            m.config.window,
            scoring_stride(m.config.window, fgd_stride)
        ));
    }
    if !scored.problems.is_empty() {
        r.push_str("\nLeft out:\n\n");
        for p in &scored.problems {
            r.push_str(&format!("- {p}\n"));
        }
    }
    r
}

/// The plots of a scoring: files, the report lines that show them, and the
/// plots that could not be drawn.
pub struct Plots {
    /// (file name, PNG bytes).
    pub files: Vec<(String, Vec<u8>)>,
    pub markdown: String,
    pub problems: Vec<String>,
}

/// Draw the plots of a scoring; `suffix` (a split) tags titles and file names.
pub fn plots(scored: &Scored, joints: &[String], suffix: &str) -> Plots {
    let mut files = Vec::new();
    let mut md = String::new();
    let mut problems = Vec::new();
    let split = if suffix.is_empty() {
        String::new()
    } else {
        format!(" ({suffix})")
    };
    let tag = if suffix.is_empty() {
        String::new()
    } else {
        format!("_{suffix}")
    };
    let mut add = |name: String, what: &str, png: Result<Vec<u8>, String>| match png {
        Ok(bytes) => {
            md.push_str(&format!("\n![{what}]({name})\n"));
            files.push((name, bytes));
        }
        Err(e) => problems.push(format!("plot {name}: {e}")),
    };
    let title = format!("Wrist speed histograms{split}");
    add(
        format!("speed_histograms{tag}.png"),
        &title,
        plot::speed_histograms(&scored.systems, &title),
    );
    let title = format!("Mean jerk per joint{split}");
    add(
        format!("joint_jerk{tag}.png"),
        &title,
        plot::joint_jerk(&scored.systems, joints, &title),
    );
    if scored.systems.iter().any(|s| matches!(s.fgd, Some(Ok(_)))) {
        let title = format!("FGD per system{split}");
        add(
            format!("fgd{tag}.png"),
            &title,
            plot::fgd_bars(&scored.systems, &title),
        );
    }
    Plots {
        files,
        markdown: md,
        problems,
    }
}

/// Sentences the `evaluate` stage's report shows as animations (natural
/// motion beside each model's).
pub const PREVIEW_SENTENCES: usize = 2;

/// One GIF per preview sentence (`preview_<sentence>.gif`) and the report's
/// section showing them.
pub fn preview_section(
    previews: &[(String, Vec<(String, gesture_formats::bvh::Bvh)>)],
    fps: f64,
    files: &mut BTreeMap<String, Vec<u8>>,
    problems: &mut Vec<String>,
) -> String {
    use gesture_eval::preview::{Motion, PreviewParams, Scene, gif};
    if previews.is_empty() {
        return String::new();
    }
    let mut out = String::from(
        "\n## Previews\n\nStick figures (front and side views) of natural motion and each \
         model's prediction for the first sentences of the split, at the frame grid's rate \
         (`gesture preview` draws any BVH files the same way).\n\n",
    );
    for (sentence, motions) in previews {
        let scene = Scene {
            motions: motions
                .iter()
                .map(|(name, bvh)| Motion { name, bvh })
                .collect(),
            words: &[],
            loudness: None,
        };
        let params = PreviewParams {
            fps: fps.min(20.0),
            ..PreviewParams::default()
        };
        match gif(&scene, &params) {
            Ok((bytes, _)) => {
                let name = format!("preview_{sentence}.gif");
                let labels: Vec<&str> = motions.iter().map(|(n, _)| n.as_str()).collect();
                out.push_str(&format!(
                    "{sentence} ({}):\n\n![{sentence}]({name})\n\n",
                    labels.join(", ")
                ));
                files.insert(name, bytes);
            }
            Err(e) => problems.push(format!("preview of {sentence}: {e}")),
        }
    }
    out
}

/// The evaluation's few headline figures, as `make demo` prints them.
pub const SUMMARY_FILE: &str = "summary.txt";

/// Five lines: per measure, the full model against the controls and the
/// ablations, on the test split (the dev split's FGD last).
pub fn summary_text(stats: &BTreeMap<String, f64>, splits: &[String]) -> String {
    let split = splits
        .iter()
        .find(|s| *s == "test")
        .or(splits.last())
        .map_or("test", String::as_str);
    let line = |label: &str, key: &str, split: &str, digits: usize, note: &str| {
        let prefix = format!("{key}_{split}_");
        let mut parts: Vec<(String, f64)> = stats
            .iter()
            .filter_map(|(k, v)| k.strip_prefix(&prefix).map(|n| (n.to_string(), *v)))
            .filter(|(n, _)| n != "dae_reconstruction" && (key == "beat" || n != "natural"))
            .collect();
        // The model first, then the others by name.
        parts.sort_by_key(|(n, _)| (n != "model", n.clone()));
        let values: Vec<String> = parts
            .iter()
            .map(|(n, v)| format!("{n} {v:.digits$}"))
            .collect();
        format!(
            "{label:<18}{}{note}\n",
            if values.is_empty() {
                "not scored".to_string()
            } else {
                values.join(" | ")
            }
        )
    };
    let sentences = stats
        .get(&format!("sentences_{split}"))
        .copied()
        .unwrap_or(0.0);
    let mut out = format!("{split} split, {sentences} sentences:\n");
    out += &line("  FGD", "fgd", split, 2, " (lower is better)");
    out += &line("  code MSE", "code_mse", split, 4, " (lower is better)");
    out += &line(
        "  beat timing",
        "beat",
        split,
        3,
        " (1: on the beats, 0.5: unrelated)",
    );
    if let Some(dev) = splits.iter().find(|s| s.as_str() != split) {
        out += &line(&format!("  FGD, {dev}"), "fgd", dev, 2, "");
    }
    out
}

/// A system's sequences, in name order.
fn sequences_of(r: &Rotations) -> Vec<&[f64]> {
    r.values().map(|(v, _)| v.as_slice()).collect()
}

/// Centimetres per metre: our positions to the Leaderboard's.
const CM_PER_M: f64 = 100.0;

/// One system's rotation sequences by sequence name: (values, values per frame).
pub type Rotations = BTreeMap<String, (Vec<f64>, usize)>;

/// The GENEA Leaderboard table ([`gesture_eval::eval::leaderboard`]): its
/// rows (metric `fd_g`, `fd_k`, `var_k`, `l1_div`; one value per system over
/// every sequence, on `split`) and its markdown. `systems` start with
/// natural motion; `positions` (cm) give L1-div in metres, the
/// Leaderboard's smplx unit.
pub fn leaderboard_table(
    systems: &[(String, Rotations)],
    positions: &[(String, &Sequences)],
    split: Option<&str>,
    rotations: &str,
    units: &Units,
    problems: &mut Vec<String>,
) -> (Vec<MetricRow>, String, Replicates) {
    let mut rows = Vec::new();
    let mut reps = Replicates::new();
    let mut md = format!(
        "\n### GENEA Leaderboard measures (weight-free)\n\nFD_g, FD_k and var_k as \
         `GENEALeaderboard/objective_metric`'s `evaluation_a2p`: the Frechet distance to natural \
         motion of the pooled per-frame rotation vectors and of their frame differences, and the \
         mean per-dimension variance over each sequence's frames (rotations: {rotations}); \
         L1-div EMAGE's `L1div` formula on this evaluation's positions (m): the mean absolute \
         deviation from each sequence's mean, per frame (not the Leaderboard's value, which \
         takes all 55 smplx joints with the root orientation at zero, at 30 fps).\n\n\
         | system | FD_g | FD_k | var_k | L1-div (m) |\n|---|---|---|---|---|\n"
    );
    let Some((_, natural)) = systems.first() else {
        return (rows, md, reps);
    };
    // One width over natural motion's sequences, else no distances at all.
    let width = |r: &Rotations| -> Result<Option<usize>, String> {
        let mut widths: Vec<usize> = r.values().map(|(_, d)| *d).collect();
        widths.sort_unstable();
        widths.dedup();
        match widths[..] {
            [] => Ok(None),
            [d] => Ok(Some(d)),
            _ => Err(format!(
                "values per frame differ between sequences: {widths:?}"
            )),
        }
    };
    let natural_width = match width(natural) {
        Ok(d) => d,
        Err(e) => {
            problems.push(format!(
                "leaderboard measures: natural motion's {e}; none computed"
            ));
            None
        }
    };
    // Four significant figures: the small distances of near-natural systems stay readable.
    let fmt = |v: Option<f64>| match v {
        None => "-".to_string(),
        Some(0.0) => "0".to_string(),
        Some(v) if v.abs() >= 0.01 => format!("{v:.4}"),
        Some(v) => format!("{v:.3e}"),
    };
    let mut usable_systems: Vec<(String, &Rotations, usize)> = Vec::new();
    for (name, seqs) in systems {
        if let Some((_, p)) = positions.iter().find(|(n, _)| n == name) {
            l1_replicates(name, p, units, &mut reps);
        }
        let missing = natural.keys().filter(|k| !seqs.contains_key(*k)).count();
        let usable = match (width(seqs), natural_width) {
            (Ok(Some(d)), Some(n)) if d == n && missing == 0 => Some(d),
            (_, None) => None,
            (Ok(Some(d)), Some(n)) if d != n => {
                problems.push(format!(
                    "leaderboard measures: {name} has {d} values per frame, natural motion {n}"
                ));
                None
            }
            (Err(e), _) => {
                problems.push(format!("leaderboard measures: {name}'s {e}"));
                None
            }
            _ => {
                // The Leaderboard refuses a system without every take.
                problems.push(format!(
                    "leaderboard measures: {name} lacks {missing} of natural motion's {} sequences",
                    natural.len()
                ));
                None
            }
        };
        if let Some(d) = usable {
            usable_systems.push((name.clone(), seqs, d));
        }
        let (g, k, var) = match usable {
            Some(d) => (
                fd_g(&sequences_of(natural), &sequences_of(seqs), d),
                fd_k(&sequences_of(natural), &sequences_of(seqs), d),
                var_k(&sequences_of(seqs), d),
            ),
            None => (None, None, None),
        };
        let l1 = positions
            .iter()
            .find(|(n, _)| n == name)
            .and_then(|(_, p)| {
                let metres: Vec<Vec<f64>> = p
                    .values()
                    .map(|x| x.values.iter().map(|v| v / CM_PER_M).collect())
                    .collect();
                let width = p.values().next()?.width();
                l1_div(&metres.iter().map(Vec::as_slice).collect::<Vec<_>>(), width)
            });
        for (metric, value, unit) in [
            ("fd_g", g, "rad^2"),
            ("fd_k", k, "rad^2"),
            ("var_k", var, "rad^2"),
            ("l1_div", l1, "m"),
        ] {
            if let Some(value) = value {
                rows.push(MetricRow::overall(name, split, metric, value, unit));
            }
        }
        md += &format!(
            "| {name} | {} | {} | {} | {} |\n",
            fmt(g),
            fmt(k),
            fmt(var),
            fmt(l1)
        );
    }
    rotation_replicates(&usable_systems, units, &mut reps);
    (rows, md, reps)
}

/// L1-div's replicates: the drawn sequences' summed deviations over their frames.
fn l1_replicates(name: &str, p: &Sequences, units: &Units, reps: &mut Replicates) {
    let parts: BTreeMap<String, (f64, f64)> = p
        .iter()
        .filter_map(|(k, x)| {
            let m: Vec<f64> = x.values.iter().map(|v| v / CM_PER_M).collect();
            let v = l1_div(&[&m], x.width())?;
            Some((k.clone(), (v * x.frames() as f64, x.frames() as f64)))
        })
        .collect();
    reps.insert((name.to_string(), "l1_div".into()), units.ratio(&parts));
}

/// FD_g's, FD_k's and var_k's replicates of the usable systems (natural
/// motion first): the drawn sequences' frames and differences pooled anew.
fn rotation_replicates(
    usable: &[(String, &Rotations, usize)],
    units: &Units,
    reps: &mut Replicates,
) {
    let Some((first, natural, d)) = usable.first() else {
        return;
    };
    if first != "natural" {
        return;
    }
    let frames = |r: &Rotations| -> Vec<Vec<f64>> {
        units
            .names
            .iter()
            .map(|n| r.get(n).map_or(Vec::new(), |x| x.0.clone()))
            .collect()
    };
    let diffs = |r: &Rotations| -> Vec<Vec<f64>> {
        frames(r)
            .iter()
            .map(|f| differences(&[f.as_slice()], *d))
            .collect()
    };
    for (metric, of) in [
        ("fd_g", &frames as &dyn Fn(&Rotations) -> Vec<Vec<f64>>),
        ("fd_k", &diffs),
    ] {
        // Natural motion against itself is 0 by definition: not drawn.
        let nat = Moments::new(&of(natural), *d);
        let moments: Vec<Moments> = usable[1..]
            .iter()
            .map(|(_, r, _)| Moments::new(&of(r), *d))
            .collect();
        let refs: Vec<&Moments> = moments.iter().collect();
        let r = frechet_replicates(&units.draws, &nat, &refs);
        reps.insert((first.clone(), metric.into()), vec![0.0; r.len()]);
        for (k, (name, _, _)) in usable[1..].iter().enumerate() {
            reps.insert(
                (name.clone(), metric.into()),
                r.iter().map(|x| x[k]).collect(),
            );
        }
    }
    for (name, r, _) in usable {
        let v: BTreeMap<String, f64> = r
            .iter()
            .filter_map(|(k, x)| var_k(&[x.0.as_slice()], *d).map(|v| (k.clone(), v)))
            .collect();
        reps.insert((name.clone(), "var_k".into()), units.mean(&v));
    }
}

/// The stage's code MSE and beat timing section of `split` (empty without a table).
pub fn extras_section(split: &str, table: &str) -> String {
    if table.is_empty() {
        return String::new();
    }
    format!(
        "\n### {split}: code MSE and beat timing\n\nCode MSE: each frame's DAE code against \
         natural motion's (a model's own predicted code), mean over frames and code dimensions. \
         Beat timing: per sentence, the share of shifted timings (0.25-1 s either way) that the \
         planted beats' timing out-correlates with the summed wrist speed, mean over sentences \
         (1: on the beats, 0.5: unrelated motion or none).\n\n{table}"
    )
}
