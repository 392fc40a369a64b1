//! Stage `evaluate`: the GENEA objective measures on the dev and test
//! splits -> artifact `evaluation` (`<build>/evaluate/evaluation/`:
//! metrics.parquet, report.md and the PNG plots of each split).
//!
//! Systems, each drawn on the sentence's recording's skeleton with that
//! recording's mean pose for the channels the exp maps do not drive:
//! - `natural`: the motion table's exp maps (the reference);
//! - `mean_pose`: the training split's mean exp maps (motion_stats), held still;
//! - `mismatched`: each sentence gets the natural motion of a sentence of
//!   another recording (the challenge's control M), drawn by seed;
//! - `dae_reconstruction`: natural motion through the DAE (the
//!   representation's upper bound);
//! - every model of the predictions (`model`, the ablations, `flow` and its
//!   samples `flow_s2`, ...): their smoothed exp maps.
//!
//! Beside the GENEA measures: the code MSE, the beat timing score (where the
//! corpus has `Beats/`) and the diversity across a generative model's samples.

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_eval::eval::beats::BEATS_DIR;
use gesture_eval::eval::extras::Extras;
use gesture_eval::eval::score::{Sequences, score};
use gesture_eval::eval::{EvaluateParams, metrics_table};
use serde::{Deserialize, Serialize};

use super::dae_model::{DaeModelStage, f64_column};
use super::eval_data::{
    BEATS_OF, MOTION_OF, PREDICTIONS_OF, RECORDINGS_OF, RecordingMotion, Render, add_body_model,
    beats_of, ids, load_body_model, mismatched, natural_positions, pool, predictions_of,
    sentence_speech, to_f32,
};
use super::evaluate_card::{CardSplit, with_card};
use super::evaluate_diversity::diversity;
use super::evaluate_report::{
    PREVIEW_SENTENCES, Rotations, SUMMARY_FILE, extras_section, leaderboard_table, plots,
    preview_section, summary_text,
};
use super::evaluate_uncertainty::{beyond_genea, split_uncertainty};
use super::fgd_model::FgdModelStage;
use super::ingest::Ingest;
use super::motion::Motion;
use super::motion_stats::MotionStats;
use super::plan::{add_artifact, add_corpus_shard, add_split};
use super::predict::Predict;
use super::{
    ArtifactDef, ArtifactIn, ArtifactOutput, Ctx, FitWork, Inputs, Output, Plan, PlannedShard,
    StageDef, StageRef, TableIn, corpus_fingerprint,
};
use gesture_eval::eval::uncertainty::{Units, score_replicates};

const STATS_IN: TableIn = TableIn("motion_stats");
const DAE_IN: ArtifactIn = ArtifactIn("dae");
const FGD_IN: ArtifactIn = ArtifactIn("fgd");
use crate::engine::config::Config;
use crate::engine::fit::Artifact;
use crate::engine::parquet_io;
use crate::error::PipelineError;
use gesture_eval::eval::fgd::FgdModel;
use gesture_nn::dae::model::DaeModel;

#[derive(Default)]
pub struct Evaluate;

pub const EVALUATION_ARTIFACT: ArtifactDef = ArtifactDef {
    name: "evaluation",
    version: 3,
    doc: "The objective evaluation: results.json (the results card: code version, params hash, \
          the sentences scored with their content hashes, metric versions, every overall number \
          with its bootstrap interval, the verdicts), metrics.parquet (the metrics table: one row per system x \
          split x sequence x metric), report.md (system x metric tables per split), PNG \
          plots per split (speed histograms, jerk per joint, FGD per system) and GIF previews \
          of the test split's first sentences (preview_<sentence>.gif), summary.txt (the headline \
          figures)",
};

const MOTION: StageRef = StageRef::of::<Motion>();
const RECORDINGS: StageRef = StageRef::of::<Ingest>();
const STATS: StageRef = StageRef::of::<MotionStats>();
const DAE: StageRef = StageRef::of::<DaeModelStage>();
const FGD: StageRef = StageRef::of::<FgdModelStage>();
const PREDICTIONS: StageRef = StageRef::of::<Predict>();

/// The stage's params.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct EvaluateStageParams {
    pub evaluate: EvaluateParams,
    pub motion_joints: Vec<String>,
    pub fps: f64,
    /// `[motion] body_model` (SMPL builds); left out when empty.
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub body_model: String,
}

impl StageDef for Evaluate {
    type Params = EvaluateStageParams;
    const NAME: &'static str = "evaluate";
    /// 3: previews, summary.txt; 5: the Leaderboard's measures; 6: intervals,
    /// verdicts; 7: the mismatch test on local rotations.
    const VERSION: u32 = 8;
    const OUTPUT: Output = Output::Artifact(&EVALUATION_ARTIFACT);
    const UPSTREAM: &'static [StageRef] = &[MOTION, RECORDINGS, STATS, DAE, FGD, PREDICTIONS];

    fn params(config: &Config) -> EvaluateStageParams {
        EvaluateStageParams {
            evaluate: config.evaluate.clone(),
            motion_joints: config.motion.joints.clone(),
            fps: config.segment.fps,
            body_model: config.motion.body_model.clone(),
        }
    }

    fn plan(&self, ctx: &Ctx<'_>, p: &EvaluateStageParams) -> Result<Plan, PipelineError> {
        let mut inputs = Inputs::default();
        add_body_model(ctx, &p.body_model, &mut inputs);
        add_corpus_shard(ctx, Self::NAME, STATS, STATS_IN, &mut inputs)?;
        let mut splits = vec!["train".to_string()];
        splits.extend(p.evaluate.splits.iter().filter(|s| *s != "train").cloned());
        for split in &splits {
            let (m, r) = (MOTION_OF.split(split), RECORDINGS_OF.split(split));
            add_split(
                ctx,
                Self::NAME,
                (MOTION, RECORDINGS),
                split,
                &m,
                &mut inputs,
            )?;
            add_split(
                ctx,
                Self::NAME,
                (RECORDINGS, RECORDINGS),
                split,
                &r,
                &mut inputs,
            )?;
            if split == "train" {
                continue;
            }
            add_split(
                ctx,
                Self::NAME,
                (PREDICTIONS, RECORDINGS),
                split,
                &PREDICTIONS_OF.split(split),
                &mut inputs,
            )?;
            for id in ids(&inputs, &r) {
                let rel = format!("{BEATS_DIR}/{id}.csv");
                if ctx.has_corpus_file(&rel) {
                    let fp = corpus_fingerprint(ctx, &rel);
                    inputs.corpus(BEATS_OF.split(split).of(&id), &rel, fp);
                }
            }
        }
        add_artifact(ctx, Self::NAME, DAE, DAE_IN, &mut inputs);
        add_artifact(ctx, Self::NAME, FGD, FGD_IN, &mut inputs);
        Ok(Plan::one(inputs))
    }

    fn fit(
        &self,
        ctx: &Ctx<'_>,
        params: &EvaluateStageParams,
        shard: &PlannedShard,
        work: &FitWork<'_>,
    ) -> Result<ArtifactOutput, InputError> {
        let started = std::time::Instant::now();
        let e = &params.evaluate;
        let inputs = &shard.inputs;
        let render = Render {
            model_joints: &params.motion_joints,
            joints: &e.joints,
            fps: params.fps,
        };
        let width = params.motion_joints.len() * 3;
        let mean = f64_column(&inputs.read(STATS_IN)?, "mean")?;
        if mean.len() != width {
            return Err(InputError::at(
                "motion_stats.mean",
                format!("{} values, the motion's joints have {width}", mean.len()),
            ));
        }
        let mut problems = Vec::new();
        let dae = match inputs.artifact_dir(DAE_IN) {
            Ok(d) => Some(DaeModel::load(d)?),
            Err(_) => {
                problems.push("dae_reconstruction: no DAE model (dae_model not built)".to_string());
                None
            }
        };
        let encoder = match inputs.artifact_dir(FGD_IN) {
            Ok(d) => Some(FgdModel::load(d)?),
            Err(_) => {
                problems.push("FGD: no encoder (fgd_model not built or failed)".to_string());
                None
            }
        };
        let body = load_body_model(ctx, inputs)?;
        let train = pool(inputs, &MOTION_OF.split("train"))?;
        let train_positions = natural_positions(ctx, inputs, "train", body.as_ref(), &render)?;
        let mut everything = Vec::new();
        for split in ["train".to_string()].iter().chain(&e.splits) {
            everything.extend(pool(inputs, &MOTION_OF.split(split))?);
        }
        // The previews' sentences: the first few of the test split (else the last split scored).
        let preview_split = e.splits.iter().find(|s| *s == "test").or(e.splits.last());
        let mut previews = Vec::new();
        let mut rows = Vec::new();
        let mut report = String::from("# Objective evaluation\n");
        let mut files = BTreeMap::new();
        let mut stats = BTreeMap::new();
        let (mut all_compared, mut card_splits) = (Vec::new(), Vec::new());
        for split in &e.splits {
            let mut groups = BTreeMap::new();
            let mut hashes = Vec::new();
            let mut speech = gesture_eval::eval::speech::Speech::new();
            let (mut natural, mut still, mut other, mut recon) = (
                Sequences::new(),
                Sequences::new(),
                Sequences::new(),
                Sequences::new(),
            );
            let families = (MOTION_OF.split(split), RECORDINGS_OF.split(split));
            let mut models: BTreeMap<String, Sequences> = BTreeMap::new();
            let mut extras = Extras::default();
            // Each system's exp maps by sentence, for the Leaderboard's measures.
            let mut rotations: BTreeMap<String, Rotations> = BTreeMap::new();
            for id in ids(inputs, &families.0) {
                let Some(rec) = RecordingMotion::load(
                    ctx,
                    inputs,
                    &id,
                    (&families.0, &families.1),
                    body.as_ref(),
                )?
                else {
                    continue;
                };
                let predicted = predictions_of(inputs, &PREDICTIONS_OF.split(split), &id)?;
                sentence_speech(
                    ctx,
                    inputs,
                    (&families.1, &rec),
                    width,
                    params.fps,
                    &mut speech,
                )?;
                let onsets = beats_of(ctx, inputs, &BEATS_OF.split(split), &id)?;
                for ((sentence, expmap), &start) in rec.sentences.iter().zip(&rec.starts) {
                    let frames = expmap.len() / width;
                    if frames < 4 {
                        continue;
                    }
                    let truth = match &dae {
                        Some(m) => Some(m.encode(&to_f32(expmap))?),
                        None => None,
                    };
                    // Each system's positions, code MSE and beat timing.
                    let mut add = |name: &str,
                                   exp: &[f64],
                                   code: Option<Vec<f32>>,
                                   seqs: &mut Sequences|
                     -> Result<(), InputError> {
                        let pos = rec.positions(exp, &render)?;
                        if let Some(o) = &onsets {
                            extras.add_beats(name, sentence, &pos, start, o)?;
                        }
                        if let (Some(t), Some(m)) = (&truth, &dae) {
                            let c = match code {
                                Some(c) => c,
                                None => m.encode(&to_f32(exp))?,
                            };
                            extras.add_code(name, sentence, &c, t);
                        }
                        seqs.insert(sentence.clone(), pos);
                        rotations
                            .entry(name.to_string())
                            .or_default()
                            .insert(sentence.clone(), (exp.to_vec(), width));
                        Ok(())
                    };
                    add("natural", expmap, None, &mut natural)?;
                    let bytes: Vec<u8> = expmap.iter().flat_map(|v| v.to_le_bytes()).collect();
                    hashes.push((sentence.clone(), blake3::hash(&bytes).to_hex().to_string()));
                    groups.insert(sentence.clone(), id.clone());
                    let held: Vec<f64> = mean.iter().copied().cycle().take(expmap.len()).collect();
                    add("mean_pose", &held, None, &mut still)?;
                    match mismatched(&everything, (&id, sentence), frames, width, e.seed) {
                        Some(m) => add("mismatched", &m, None, &mut other)?,
                        None => problems.push(format!(
                            "mismatched/{sentence}: no other recording to take motion from"
                        )),
                    }
                    if let Some(model) = &dae {
                        let y: Vec<f64> = model
                            .reconstruct(&to_f32(expmap))?
                            .into_iter()
                            .map(f64::from)
                            .collect();
                        add("dae_reconstruction", &y, None, &mut recon)?;
                    }
                    if Some(split) == preview_split && previews.len() < PREVIEW_SENTENCES {
                        let mut motions = vec![("natural".to_string(), rec.bvh(expmap, &render)?)];
                        for (name, by_sentence) in &predicted {
                            if let Some(p) = by_sentence.get(sentence) {
                                motions.push((name.clone(), rec.bvh(&p.expmap, &render)?));
                            }
                        }
                        previews.push((sentence.clone(), motions));
                    }
                    for (name, by_sentence) in &predicted {
                        match by_sentence.get(sentence) {
                            Some(p) if p.expmap.len() == expmap.len() => {
                                let seqs = models.entry(name.clone()).or_default();
                                add(name, &p.expmap, Some(p.code.clone()), seqs)?;
                            }
                            Some(p) => problems.push(format!(
                                "{name}/{sentence}: {} predicted frames, the motion has {frames}",
                                p.expmap.len() / width
                            )),
                            None => problems.push(format!("{name}/{sentence}: not predicted")),
                        }
                    }
                }
            }
            if natural.is_empty() {
                problems.push(format!("{split}: no sentences with motion"));
                continue;
            }
            let mut systems = vec![
                ("natural".to_string(), &natural),
                ("mean_pose".to_string(), &still),
            ];
            if !other.is_empty() {
                systems.push(("mismatched".to_string(), &other));
            }
            if dae.is_some() {
                systems.push(("dae_reconstruction".to_string(), &recon));
            }
            for (name, seqs) in &models {
                // Every sentence or none: the measures compare the same sentences.
                if seqs.len() == natural.len() {
                    systems.push((name.clone(), seqs));
                } else {
                    problems.push(format!(
                        "{name}: {} of {} sentences predicted, not scored",
                        seqs.len(),
                        natural.len()
                    ));
                }
            }
            let mut scored = score(
                &natural,
                &systems,
                &groups,
                &e.score_params(),
                encoder.as_ref(),
                Some(split),
            )?;
            let units = Units::new(natural.keys().cloned().collect(), e.replicates, e.seed);
            let mut reps = score_replicates(
                &units,
                &scored.rows,
                &natural,
                &systems,
                &groups,
                &e.score_params(),
                encoder.as_ref(),
                e.seed,
            )?;
            let first_row = rows.len();
            for s in &scored.systems {
                if let Some(Ok((f, _))) = s.fgd {
                    stats.insert(format!("fgd_{split}_{}", s.name), f);
                }
            }
            stats.insert(format!("sentences_{split}"), natural.len() as f64);
            rows.append(&mut scored.rows);
            rows.extend(extras.rows(split));
            reps.extend(extras.replicates(&units));
            for (name, _) in &systems {
                if let Some(v) = extras.code_mse(name) {
                    stats.insert(format!("code_mse_{split}_{name}"), v);
                }
                if let Some(v) = extras.beat_score(name) {
                    stats.insert(format!("beat_{split}_{name}"), v);
                }
            }
            let header = format!(
                "Split {split}: {} sentences (AJ, AA, histograms per sentence; CCA per recording, \
                 over its sentences concatenated); fps {}, joints {}",
                natural.len(),
                params.fps,
                e.joints.join(", ")
            );
            let text = super::evaluate_report::report(
                split,
                &header,
                &scored,
                encoder.as_ref(),
                e.fgd_stride,
            );
            report.push_str(&format!("\n#{text}"));
            report.push_str(&extras_section(split, &extras.markdown()));
            // The Leaderboard's measures on the motion table's exp maps, in
            // the scored systems' order.
            let board: Vec<(String, Rotations)> = systems
                .iter()
                .filter_map(|(n, _)| Some((n.clone(), rotations.remove(n)?)))
                .collect();
            let (mut board_rows, board_md, board_reps) = leaderboard_table(
                &board,
                &systems,
                Some(split),
                "the motion table's exp maps of the model's joints on the frame grid, per sentence, \
                 so var_k and L1-div are over sentences, not whole takes",
                &units,
                &mut problems,
            );
            rows.append(&mut board_rows);
            reps.extend(board_reps);
            report.push_str(&board_md.replacen("### ", &format!("### {split}: "), 1));
            let train_rotations: Vec<&[f64]> = train.iter().map(|(_, _, v)| v.as_slice()).collect();
            let inputs = (&systems[..], &board[..], &train_rotations[..], width);
            let (more_rows, more_reps, md) =
                beyond_genea(inputs, &render, &speech, &units, split, &train_positions);
            let (div_rows, div_reps, div_md) = diversity(&models, &natural, &groups, &units, split);
            rows.extend(more_rows.into_iter().chain(div_rows));
            reps.extend(more_reps.into_iter().chain(div_reps));
            report.push_str(&(md + &div_md));
            let under_test: Vec<String> = models.keys().cloned().collect();
            let (md, compared) = split_uncertainty(
                split,
                &mut rows[first_row..],
                &reps,
                &under_test,
                e.replicates,
            );
            report.push_str(&md);
            all_compared.extend(compared);
            let sequences = std::mem::take(&mut hashes);
            card_splits.push(CardSplit {
                name: split.clone(),
                sequences,
            });
            let p = plots(&scored, &e.joints, split);
            report.push_str(&p.markdown);
            problems.extend(p.problems);
            files.extend(p.files);
            (work.log)(&format!(
                "[{}] {split}: {} sentences scored",
                Self::NAME,
                natural.len()
            ));
        }
        report.push_str(&preview_section(
            &previews,
            params.fps,
            &mut files,
            &mut problems,
        ));
        if !problems.is_empty() {
            report.push_str("\n## Not scored\n\n");
            for p in &problems {
                report.push_str(&format!("- {p}\n"));
            }
        }
        let params_json = serde_json::to_value(params).expect("params serialise");
        let (report, card) =
            with_card(&report, &params_json, &card_splits, &rows, &all_compared, e);
        files.insert("results.json".to_string(), card);
        let metrics = parquet_io::encode(&metrics_table(&rows), &[])
            .map_err(|e| InputError::new(format!("writing metrics: {e}")))?;
        files.insert("metrics.parquet".to_string(), metrics);
        files.insert("report.md".to_string(), report.into_bytes());
        files.insert(
            SUMMARY_FILE.to_string(),
            summary_text(&stats, &e.splits).into_bytes(),
        );
        Ok(ArtifactOutput::timed(files, stats, "evaluate_s", started))
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let mut parts: Vec<String> = stats
            .iter()
            .filter(|(k, _)| k.starts_with("fgd_"))
            .map(|(k, v)| format!("{} {v:.3}", &k[4..]))
            .collect();
        if parts.is_empty() {
            parts.push("no FGD".to_string());
        }
        let sentences: f64 = stats
            .iter()
            .filter(|(k, _)| k.starts_with("sentences_"))
            .fold(0.0, |a, (_, v)| a + v);
        format!("{sentences} sentences scored; FGD {}", parts.join(", "))
    }
}
