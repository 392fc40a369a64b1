//! Stage `align`: sentences + recordings + lexicon + the acoustic model (+
//! the WAV) -> table `alignments`, one shard per recording; or a corpus
//! TextGrid imported instead (`[align] import_textgrids`).

use std::collections::BTreeMap;

use gesture_align::AlignParams;
use gesture_align::model::AcousticModel;
use gesture_core::InputError;
use gesture_core::ShardOutput;
use gesture_formats::textgrid;
use gesture_schemas::ALIGNMENTS;
use gesture_stages::tables::lexicon_table::Pronouncer;

use super::align_model::{AlignModel, LEXICON_IN, add_lexicon, recording_input, textgrid_file};
use super::ingest::Ingest;
use super::lexicon::LexiconStage;
use super::plan::{RECORDINGS, SENTENCES, per_recording, upstream_manifest};
use super::segment::Segment;
use super::{
    ArtifactIn, CorpusIn, Ctx, Inputs, Output, Plan, PlannedShard, StageDef, StageRef,
    corpus_fingerprint,
};
use crate::engine::config::Config;
use crate::engine::fit::Loaded;
use crate::error::PipelineError;

/// The stage, holding the acoustic model once loaded (see [`Loaded`]).
#[derive(Default)]
pub struct Align {
    acoustic: Loaded<AcousticModel>,
}

const MODEL: StageRef = StageRef::of::<AlignModel>();
/// The input name of the model and of an imported TextGrid.
const MODEL_INPUT: ArtifactIn = ArtifactIn("acoustic_model");
const TEXTGRID: CorpusIn = CorpusIn("textgrid");

impl StageDef for Align {
    type Params = AlignParams;
    const NAME: &'static str = "align";
    const VERSION: u32 = gesture_align::VERSION;
    const OUTPUT: Output = Output::Table(&ALIGNMENTS);
    const UPSTREAM: &'static [StageRef] = &[
        StageRef::of::<Segment>(),
        StageRef::of::<Ingest>(),
        StageRef::of::<LexiconStage>(),
        MODEL,
    ];

    fn params(config: &Config) -> AlignParams {
        config.align.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, params: &AlignParams) -> Result<Plan, PipelineError> {
        let mut plan = per_recording(ctx, Self::NAME, Self::UPSTREAM[0], Self::UPSTREAM[1])?;
        let model = upstream_manifest(ctx, Self::NAME, MODEL)?;
        let model = model.shards.get("all").filter(|e| !e.failed());
        let mut lexicon = Inputs::default();
        add_lexicon(ctx, Self::NAME, &mut lexicon)?;
        for s in &mut plan.shards {
            s.inputs.absorb(&lexicon, str::to_string);
            if let Some(tg) = textgrid_file(ctx, params, &s.id) {
                s.inputs
                    .corpus(TEXTGRID.0, &tg, corpus_fingerprint(ctx, &tg));
            } else if let Some(e) = model {
                // Without a model (its fit failed) the shard fails, saying so.
                let fp = e.blake3.clone().unwrap_or_default();
                s.inputs
                    .artifact(MODEL_INPUT.0, MODEL.name, MODEL.output_dir(ctx), fp);
            }
        }
        Ok(plan)
    }

    fn run(
        &self,
        ctx: &Ctx<'_>,
        params: &AlignParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        let pron = Pronouncer::from_table(&shard.inputs.read(LEXICON_IN)?)?;
        if let Some(rel) = shard.inputs.corpus_path(TEXTGRID) {
            let bytes = ctx.read_corpus(rel)?;
            let tg = textgrid::parse(&bytes).map_err(|e| e.in_file(rel))?;
            let sentences = shard.inputs.read(SENTENCES)?;
            return gesture_align::textgrids::import_textgrid(
                &shard.id, &sentences, &tg, &pron, params,
            )
            .map_err(|e| e.in_file(rel));
        }
        if !shard.inputs.has_artifact(MODEL_INPUT) {
            return Err(InputError::new(format!(
                "no acoustic model: stage {} failed (see {}/_failures)",
                MODEL.name, MODEL.name
            )));
        }
        let model = self.acoustic.get(&shard.inputs, MODEL_INPUT)?;
        let input = recording_input(
            ctx,
            &shard.id,
            shard.inputs.table(SENTENCES)?,
            shard.inputs.table(RECORDINGS)?,
            &pron,
            params,
        )?;
        gesture_align::alignments_table(&input, &model, params)
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        let get = |k: &str| stats.get(k).copied().unwrap_or(0.0);
        format!(
            "{} sentences aligned ({:.1} min), {} could not be aligned",
            get("sentences"),
            get("frames") / 6000.0,
            get("dropped")
        )
    }
}
