//! Scoring systems against natural motion: every GENEA measure for each
//! system, as `metrics` rows, a summary per system (for the report and the
//! plots) and the problems met. Shared by `gesture evaluate` (folders of BVH)
//! and the pipeline's `evaluate` stage (tables).

use std::collections::BTreeMap;

use super::MetricRow;
use super::cca::genea_cca;
use rayon::prelude::*;

use super::fgd::{FgdModel, FgdReference};
use super::kinematics::{edges, hellinger, histogram, mean_derivative_norm, speeds, wrist_share};
use super::positions::Positions;
use gesture_core::error::InputError;

/// Sequences of one system by name (file stem or sentence id).
pub type Sequences = BTreeMap<String, Positions>;

/// The settings of the histogram measure.
#[derive(Debug, Clone)]
pub struct ScoreParams {
    /// Joints whose speeds make the histogram (default: both wrists).
    pub speed_joints: Vec<String>,
    /// Histogram range, cm/s, 1 cm/s bins (the 2020 scripts: 59).
    pub max_speed: f64,
    /// The Hellinger distance on the 2020 script's histogram (per-bin wrist share).
    pub genea2020: bool,
    /// Frames between the starts of the FGD's windows (0: half a window).
    pub fgd_stride: usize,
}

/// One system's summary.
#[derive(Debug, Clone)]
pub struct SystemScore {
    pub name: String,
    pub sequences: usize,
    /// (mean, population std) over sequences, cm/s^3 and cm/s^2.
    pub aj: (f64, f64),
    pub aa: (f64, f64),
    /// Mean jerk per joint over sequences, cm/s^3 (the joints' order).
    pub joint_jerk: Vec<f64>,
    /// The compared speed histogram, normalised to sum 1 (empty when undefined).
    pub speed_histogram: Vec<f64>,
    /// Hellinger distance to natural motion's histogram, or why undefined.
    pub hellinger: Result<f64, String>,
    /// (mean, std) of CCA over sequences, or None when undefined everywhere.
    pub cca: Option<(f64, f64)>,
    /// FGD in feature and raw space, or why undefined; None without an encoder.
    pub fgd: Option<Result<(f64, f64), String>>,
}

/// Every system's rows and summary.
#[derive(Debug, Clone, Default)]
pub struct Scored {
    pub rows: Vec<MetricRow>,
    pub systems: Vec<SystemScore>,
    pub problems: Vec<String>,
}

/// Population mean and std.
pub fn mean_std(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    (
        m,
        (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / n).sqrt(),
    )
}

/// Each joint's speed histogram (1 cm/s bins) of one sequence.
pub fn sequence_histograms(p: &Positions, max_speed: f64) -> Vec<Vec<f64>> {
    let edges = edges(max_speed, 1.0);
    speeds(p)
        .iter()
        .map(|s| histogram(s, &edges).into_iter().map(|c| c as f64).collect())
        .collect()
}

/// Each joint's speed histogram (1 cm/s bins) summed over every sequence.
fn joint_histograms(s: &Sequences, joints: usize, max_speed: f64) -> Vec<Vec<f64>> {
    let bins = edges(max_speed, 1.0).len() - 1;
    let mut h = vec![vec![0.0; bins]; joints];
    for p in s.values() {
        for (acc, c) in h.iter_mut().zip(sequence_histograms(p, max_speed)) {
            for (b, c) in acc.iter_mut().zip(c) {
                *b += c;
            }
        }
    }
    h
}

/// The histogram the Hellinger distance compares: the speed joints' counts
/// summed, or (`genea2020`) the 2020 script's per-bin wrist share over every
/// joint but the first two; Err names the bins where that share is undefined.
fn speed_histogram(s: &Sequences, joints: &[String], p: &ScoreParams) -> Result<Vec<f64>, String> {
    compared_histogram(&joint_histograms(s, joints.len(), p.max_speed), joints, p)
}

/// [`speed_histogram`] from per-joint histograms `h`.
pub fn compared_histogram(
    h: &[Vec<f64>],
    joints: &[String],
    p: &ScoreParams,
) -> Result<Vec<f64>, String> {
    let wrists: Vec<usize> = p
        .speed_joints
        .iter()
        .filter_map(|n| joints.iter().position(|j| j == n))
        .collect();
    if !p.genea2020 {
        let mut sum = vec![0.0; h.first().map_or(0, Vec::len)];
        for &j in &wrists {
            for (s, c) in sum.iter_mut().zip(&h[j]) {
                *s += c;
            }
        }
        return Ok(sum);
    }
    let all: Vec<usize> = (2.min(h.len())..h.len()).collect();
    wrist_share(h, &wrists, &all).map_err(|bins| {
        let shown: Vec<String> = bins.iter().map(|b| format!("{b}-{} cm/s", b + 1)).collect();
        format!("undefined: no speeds in bins {}", shown.join(", "))
    })
}

fn normalised(h: &[f64]) -> Vec<f64> {
    let total: f64 = h.iter().sum();
    if total > 0.0 {
        h.iter().map(|c| c / total).collect()
    } else {
        Vec::new()
    }
}

/// The name of the histogram metric.
pub fn hellinger_metric(p: &ScoreParams) -> &'static str {
    if p.genea2020 {
        "hellinger_speed_genea2020"
    } else {
        "hellinger_speed"
    }
}

/// Score `systems` (natural motion first, by convention) against `natural`.
/// `groups` maps sequences to the group their CCA is computed over (e.g. a
/// sentence to its recording; unlisted sequences are their own group).
/// `split` labels the rows; `encoder` adds the FGD.
pub fn score(
    natural: &Sequences,
    systems: &[(String, &Sequences)],
    groups: &BTreeMap<String, String>,
    p: &ScoreParams,
    encoder: Option<&FgdModel>,
    split: Option<&str>,
) -> Result<Scored, InputError> {
    let Some(first) = natural.values().next() else {
        return Err(InputError::new("no natural motion to compare with"));
    };
    let joints = first.joints.clone();
    for j in &p.speed_joints {
        if !joints.contains(j) {
            return Err(InputError::at(
                "speed joints",
                format!(
                    "'{j}' is not among the evaluated joints ({})",
                    joints.join(", ")
                ),
            ));
        }
    }
    let natural_hist = speed_histogram(natural, &joints, p);
    let natural_list: Vec<&Positions> = natural.values().collect();
    // The FGDs beside the other measures, each system's independent of the
    // others' (so the numbers do not depend on the thread count): the large
    // raw-space eigenproblems overlap with the CCAs instead of waiting.
    let (fgds, measured) = rayon::join(
        || fgd_all(encoder, &natural_list, systems, p.fgd_stride),
        || {
            systems
                .par_iter()
                .map(|(name, seqs)| {
                    let context = Context {
                        natural,
                        natural_hist: &natural_hist,
                        groups,
                        joints: &joints,
                        p,
                        split,
                    };
                    measure(name, seqs, &context)
                })
                .collect::<Vec<_>>()
        },
    );
    let mut out = Scored::default();
    for (((name, _), fgd), m) in systems.iter().zip(fgds?).zip(measured) {
        out.rows.extend(m.rows);
        if let Some(Ok((feature, raw))) = fgd {
            let row = |metric: &str, value: f64| MetricRow {
                system: name.clone(),
                split: split.map(str::to_string),
                sequence: None,
                metric: metric.to_string(),
                value,
                unit: String::new(),
                interval: None,
            };
            out.rows.push(row("fgd", feature));
            out.rows.push(row("fgd_raw", raw));
        }
        out.problems.extend(m.problem);
        out.systems.push(SystemScore { fgd, ..m.score });
    }
    Ok(out)
}

/// Each system's FGD in feature and raw space (or why undefined), the
/// reference's side computed once; None without an encoder.
type FgdResult = Option<Result<(f64, f64), String>>;

fn fgd_all(
    encoder: Option<&FgdModel>,
    natural: &[&Positions],
    systems: &[(String, &Sequences)],
    stride: usize,
) -> Result<Vec<FgdResult>, InputError> {
    let Some(model) = encoder else {
        return Ok(vec![None; systems.len()]);
    };
    for (name, seqs) in systems {
        for (stem, s) in seqs.iter() {
            model.check(s, &format!("{name}/{stem}"))?;
        }
    }
    let undefined = || {
        format!(
            "undefined (fewer than two windows of {} frames)",
            model.config.window
        )
    };
    let Some(reference) = FgdReference::new(model, natural, stride)? else {
        return Ok(vec![Some(Err(undefined())); systems.len()]);
    };
    systems
        .par_iter()
        .map(|(_, seqs)| {
            let list: Vec<&Positions> = seqs.values().collect();
            Ok(Some(match reference.distance(model, &list)? {
                Some(f) => Ok((f.feature, f.raw)),
                None => Err(undefined()),
            }))
        })
        .collect()
}

/// What every system is scored against.
struct Context<'a> {
    natural: &'a Sequences,
    natural_hist: &'a Result<Vec<f64>, String>,
    groups: &'a BTreeMap<String, String>,
    joints: &'a [String],
    p: &'a ScoreParams,
    split: Option<&'a str>,
}

/// One system's measures but the FGD: its rows, its summary (FGD unset)
/// and what was undefined.
struct Measured {
    rows: Vec<MetricRow>,
    score: SystemScore,
    problem: Option<String>,
}

fn measure(name: &str, seqs: &Sequences, c: &Context<'_>) -> Measured {
    let (natural, joints) = (c.natural, c.joints);
    let row = |sequence: Option<&str>, metric: &str, value: f64, unit: &str| MetricRow {
        system: name.to_string(),
        split: c.split.map(str::to_string),
        sequence: sequence.map(str::to_string),
        metric: metric.to_string(),
        value,
        unit: unit.to_string(),
        interval: None,
    };
    let mut rows = Vec::new();
    let (mut aj, mut aa, mut cca) = (Vec::new(), Vec::new(), Vec::new());
    let mut joint_jerk = vec![0.0; joints.len()];
    for (stem, s) in seqs.iter() {
        let j = mean_derivative_norm(s, 3);
        let a = mean_derivative_norm(s, 2);
        for (acc, v) in joint_jerk.iter_mut().zip(&j) {
            *acc += v / seqs.len() as f64;
        }
        aj.push(j.iter().sum::<f64>() / j.len() as f64);
        aa.push(a.iter().sum::<f64>() / a.len() as f64);
        rows.push(row(Some(stem), "aj", *aj.last().expect("pushed"), "cm/s^3"));
        rows.push(row(Some(stem), "aa", *aa.last().expect("pushed"), "cm/s^2"));
    }
    // CCA per group: each group's sequences concatenated (each pair
    // trimmed to the shorter first), so that it sees enough frames.
    let mut grouped: BTreeMap<&str, (Vec<f64>, Vec<f64>)> = BTreeMap::new();
    for (stem, s) in seqs.iter() {
        if let Some(n) = natural.get(stem) {
            let frames = n.frames().min(s.frames());
            let w = s.width();
            let group = c.groups.get(stem).map_or(stem.as_str(), String::as_str);
            let (x, y) = grouped.entry(group).or_default();
            x.extend_from_slice(&n.values[..frames * w]);
            y.extend_from_slice(&s.values[..frames * w]);
        }
    }
    let w = joints.len() * 3;
    // The 2020 scripts' CCA(n_components=1, max_iter=1500), tol 1e-6; the
    // groups in parallel, collected in order.
    let correlations: Vec<(&str, Option<f64>)> = grouped
        .par_iter()
        .map(|(group, (x, y))| (*group, genea_cca(x, w, y, w, 1500, 1e-6)))
        .collect();
    let mut constant = Vec::new();
    for (group, r) in correlations {
        match r {
            Some(r) => {
                cca.push(r);
                rows.push(row(Some(group), "cca", r, ""));
            }
            None => constant.push(group),
        }
    }
    let problem = (!constant.is_empty()).then(|| {
        format!(
            "{name}: CCA undefined (constant motion) on {} of {} sequences ({})",
            constant.len(),
            grouped.len(),
            constant.join(", ")
        )
    });
    let own = speed_histogram(seqs, joints, c.p);
    let hell = match (c.natural_hist, &own) {
        (Ok(a), Ok(b)) => hellinger(a, b).ok_or_else(|| "undefined (no speeds)".to_string()),
        (Err(why), _) => Err(format!("{why} (natural)")),
        (_, Err(why)) => Err(why.clone()),
    };
    if let Ok(h) = hell {
        rows.push(row(None, hellinger_metric(c.p), h, ""));
    }
    let (ajm, ajs) = mean_std(&aj);
    let (aam, aas) = mean_std(&aa);
    rows.push(row(None, "aj", ajm, "cm/s^3"));
    rows.push(row(None, "aa", aam, "cm/s^2"));
    let cca = (!cca.is_empty()).then(|| mean_std(&cca));
    if let Some((m, _)) = cca {
        rows.push(row(None, "cca", m, ""));
    }
    Measured {
        rows,
        score: SystemScore {
            name: name.to_string(),
            sequences: seqs.len(),
            aj: (ajm, ajs),
            aa: (aam, aas),
            joint_jerk,
            speed_histogram: own.as_deref().map(normalised).unwrap_or_default(),
            hellinger: hell,
            cca,
            fgd: None,
        },
        problem,
    }
}

/// The report's system x metric table (markdown).
pub fn report_table(systems: &[SystemScore]) -> String {
    let with_fgd = systems.iter().any(|s| s.fgd.is_some());
    let mut t = String::from(
        "| system | sequences | AJ (cm/s^3) | AA (cm/s^2) | Hellinger (speed) | CCA |",
    );
    if with_fgd {
        t.push_str(" FGD | FGD (raw) |");
    }
    t.push_str("\n|---|---|---|---|---|---|");
    if with_fgd {
        t.push_str("---|---|");
    }
    t.push('\n');
    for s in systems {
        let cca = s.cca.map_or("undefined".to_string(), |(m, d)| {
            format!("{m:.3} +- {d:.3}")
        });
        let hell = match &s.hellinger {
            Ok(h) => format!("{h:.4}"),
            Err(why) => why.clone(),
        };
        t.push_str(&format!(
            "| {} | {} | {:.1} +- {:.1} | {:.1} +- {:.1} | {hell} | {cca} |",
            s.name, s.sequences, s.aj.0, s.aj.1, s.aa.0, s.aa.1
        ));
        if with_fgd {
            match &s.fgd {
                Some(Ok((f, r))) => t.push_str(&format!(" {f:.3} | {r:.1} |")),
                Some(Err(why)) => t.push_str(&format!(" {why} | |")),
                None => t.push_str(" | |"),
            }
        }
        t.push('\n');
    }
    t
}
