//! The results card (`results.json`): what was scored, with which code and
//! params, and every number with its interval; shared by the `evaluate`
//! stage and `gesture evaluate`.

use gesture_eval::eval::MetricRow;
use gesture_eval::eval::uncertainty::Comparison;

/// What each metric's formula follows, and its version here (a version
/// changes whenever a formula's numbers would).
pub const METRIC_VERSIONS: &[(&str, &str)] = &[
    (
        "aj",
        "1: GENEA 2020 calc_jerk (mean jerk norm over frames and joints)",
    ),
    ("aa", "1: GENEA 2020 calc_jerk at order 2"),
    (
        "hellinger_speed",
        "1: wrists' speed histograms, 1 cm/s bins, Hellinger distance",
    ),
    ("cca", "1: GENEA 2020 CCA, one component, per recording"),
    (
        "fgd",
        "1: this build's FGD encoder; not comparable across encoders",
    ),
    ("fd_g", "1: GENEA Leaderboard evaluation_a2p, pooled frames"),
    (
        "fd_k",
        "1: GENEA Leaderboard evaluation_a2p, pooled frame differences",
    ),
    ("var_k", "1: GENEA Leaderboard evaluation_a2p"),
    ("l1_div", "1: EMAGE L1div on this evaluation's positions"),
    (
        "bc_a2m",
        "1: GENEA Leaderboard BC (EMAGE metric_modified.py), onsets as librosa 0.11",
    ),
    ("bc_m2a", "1: the same, motion beats to onsets"),
    ("beat_precision", "1: motion beats within 0.1 s of an onset"),
    ("beat_recall", "1: onsets within 0.1 s of a motion beat"),
    (
        "mismatch_win",
        "2: the beat joints' local angular speeds (ln(ratio + 0.1), averaged) against the onset strength, Pearson, sigma 0.1 s",
    ),
    (
        "beat_timing",
        "1: the demo's planted beats, rank among shifted timings",
    ),
    ("code_mse", "1: DAE code MSE against natural motion's"),
    (
        "plaus_still_wrists",
        "1: wrist speeds (each wrist, frame to frame) under 1 cm/s, share",
    ),
    (
        "seed_spread",
        "1: mean joint distance between a generative model's samples of a sentence (natural: to the other recordings' sentences), cm",
    ),
    (
        "seed_l1_div",
        "1: mean absolute deviation from the samples' mean, per coordinate and frame, cm",
    ),
];

/// One scored split of the card: its name and each sequence's content hash.
pub struct CardSplit {
    pub name: String,
    pub sequences: Vec<(String, String)>,
}

/// The results card (`results.json`): the code version, the params' hash,
/// the splits scored (sequence ids and content hashes), the metric
/// versions, the bootstrap's settings, every overall number with its
/// interval, and the verdicts.
pub fn results_card(
    params: &serde_json::Value,
    splits: &[CardSplit],
    rows: &[MetricRow],
    comparisons: &[Comparison],
    replicates: usize,
    seed: u64,
) -> serde_json::Value {
    use serde_json::json;
    let numbers: Vec<serde_json::Value> = rows
        .iter()
        .filter(|r| r.sequence.is_none())
        .map(|r| {
            json!({
                "system": r.system, "split": r.split, "metric": r.metric, "value": r.value,
                "unit": r.unit, "low": r.interval.map(|i| i.low), "high": r.interval.map(|i| i.high),
            })
        })
        .collect();
    let verdicts: Vec<serde_json::Value> = comparisons
        .iter()
        .map(|c| {
            json!({
                "system": c.system, "against": c.against, "metric": c.metric,
                "difference": c.difference, "low": c.interval.low, "high": c.interval.high,
                "verdict": c.verdict,
            })
        })
        .collect();
    let versions: serde_json::Map<String, serde_json::Value> = METRIC_VERSIONS
        .iter()
        .map(|(k, v)| (k.to_string(), json!(v)))
        .collect();
    json!({
        "card": 1,
        "code_version": env!("CARGO_PKG_VERSION"),
        "params_blake3": crate::engine::keys::params_hash(params),
        "params": params,
        "bootstrap": {"replicates": replicates, "seed": seed, "interval": "percentile 2.5-97.5",
                      "units": "natural motion's sequences (CCA: recordings)", "min_units": gesture_eval::eval::bootstrap::MIN_UNITS},
        "splits": splits.iter().map(|s| json!({
            "name": s.name,
            "sequences": s.sequences.iter().map(|(id, h)| json!({"id": id, "blake3": h})).collect::<Vec<_>>(),
        })).collect::<Vec<_>>(),
        "metric_versions": versions,
        "numbers": numbers,
        "verdicts": verdicts,
    })
}

/// The report's opening lines from the card.
pub fn card_header(card: &serde_json::Value) -> String {
    let splits: Vec<String> = card["splits"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|s| {
                    format!(
                        "{} ({} sequences)",
                        s["name"].as_str().unwrap_or(""),
                        s["sequences"].as_array().map_or(0, Vec::len)
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    format!(
        "Results card (`results.json`): code {}, params blake3 {}, {} bootstrap draws (seed {}); \
         scored: {}; {} numbers with their intervals and {} verdicts.\n",
        card["code_version"].as_str().unwrap_or(""),
        &card["params_blake3"].as_str().unwrap_or("")
            [..16.min(card["params_blake3"].as_str().map_or(0, str::len))],
        card["bootstrap"]["replicates"],
        card["bootstrap"]["seed"],
        splits.join(", "),
        card["numbers"].as_array().map_or(0, Vec::len),
        card["verdicts"].as_array().map_or(0, Vec::len),
    )
}

/// The stage's report opened by the card, and the card's bytes.
pub fn with_card(
    report: &str,
    params: &serde_json::Value,
    splits: &[CardSplit],
    rows: &[MetricRow],
    compared: &[Comparison],
    e: &gesture_eval::eval::EvaluateParams,
) -> (String, Vec<u8>) {
    let card = results_card(params, splits, rows, compared, e.replicates, e.seed);
    let report = report.replacen(
        "# Objective evaluation\n",
        &format!("# Objective evaluation\n\n{}", card_header(&card)),
        1,
    );
    (
        report,
        serde_json::to_vec_pretty(&card).expect("the card serialises"),
    )
}
