//! Loading a build for synthesis: its fitted models, statistics and the
//! params each stage ran with.

use std::path::Path;

use gesture_align::model::AcousticModel;
use gesture_formats::bvh::{self};
use gesture_lexicon::Lexicon;
use gesture_nn::dae::model::DaeModel;
use gesture_stages::tables::lexicon_table::LexiconParams;
use gesture_text::layout::Group;
use gesture_text::questions::QuestionSet;
use gesture_text::vector::Vectoriser;

use crate::engine::fit::Artifact;
use crate::error::PipelineError;
use crate::stages::align::Align;
use crate::stages::align_model::AlignModel;
use crate::stages::audio_features::AudioFeatures;
use crate::stages::audio_stats::AudioStats;
use crate::stages::dae_model::DaeModelStage;
use crate::stages::embedder::EmbedderStage;
use crate::stages::embedding_stats::EmbeddingStats;
use crate::stages::ingest::Ingest;
use crate::stages::lexicon::LexiconStage;
use crate::stages::models::{RENDERED, models};
use crate::stages::motion_stats::MotionStats;
use crate::stages::predict::Predict;
use crate::stages::render::{PosedSkeleton, Render, RenderStageParams, SKELETON_FILE};
use crate::stages::segment::Segment;
use crate::stages::text_features::TextFeatures;
use crate::stages::{StageDef, StageRef};
use gesture_embed::Embedder;

use super::build::{artifact, built_params, corpus_table, in_build, missing, other, output_dir};
use super::{Fitted, Synthesizer};

impl Synthesizer {
    /// Load the fitted models, statistics and params of `build`.
    pub fn load(build: &Path) -> Result<Self, PipelineError> {
        if !build.is_dir() {
            return Err(other(format!(
                "no build folder {}: train one first (`make train DATA=... BUILD=...`, or `gesture run --data DATA --build {}`)",
                build.display(),
                build.display()
            )));
        }
        let lexicon_params: LexiconParams = built_params::<LexiconStage>(build)?;
        if !lexicon_params.user_lexicon.is_empty() {
            return Err(other(format!(
                "{}: the build used a user lexicon ({}); synthesis reads CMUdict and letter-to-sound only",
                build.display(),
                lexicon_params.user_lexicon
            )));
        }
        let lexicon = Lexicon::new(None).map_err(|e| other(e.to_string()))?;
        let acoustic_dir = artifact(build, StageRef::of::<AlignModel>())?;
        let acoustic = AcousticModel::load(&acoustic_dir).map_err(|e| in_build(build, e))?;
        let embedder = Embedder::load(&artifact(build, StageRef::of::<EmbedderStage>())?)
            .map_err(|e| in_build(build, e))?;
        let dae = DaeModel::load(&artifact(build, StageRef::of::<DaeModelStage>())?)
            .map_err(|e| in_build(build, e))?;
        let audio_stats = corpus_table(build, StageRef::of::<AudioStats>())?;
        let embedding_stats = corpus_table(build, StageRef::of::<EmbeddingStats>())?;
        let fitted = |entry: &'static crate::stages::models::ModelEntry| {
            let model =
                (entry.load)(&artifact(build, entry.stage)?).map_err(|e| in_build(build, e))?;
            let vectoriser = Vectoriser::new(
                model.inputs(),
                QuestionSet::builtin(),
                &audio_stats,
                &embedding_stats,
            )
            .map_err(|e| in_build(build, e))?;
            Ok::<_, PipelineError>(Fitted {
                name: entry.system,
                model,
                vectoriser,
            })
        };
        let full = fitted(RENDERED)?;
        // For speech without words: the first model of the registry that this
        // build fitted and that reads the audio alone (the audio-only
        // ablation, when `[model] ablations` names it); a broken one is an error.
        let mut audio_only = None;
        for entry in models() {
            if entry.system != RENDERED.system && output_dir(build, entry.stage).is_dir() {
                let f = fitted(entry)?;
                if f.model.inputs().iter().all(|g| *g == Group::Audio) {
                    audio_only = Some(f);
                    break;
                }
            }
        }
        let render: RenderStageParams = built_params::<Render>(build)?;
        let render_dir = artifact(build, StageRef::of::<Render>())?;
        let skeleton_path = render_dir.join(SKELETON_FILE);
        let skeleton_text = std::fs::read_to_string(&skeleton_path)
            .map_err(|_| missing(build, Render::NAME, "render skeleton", &skeleton_path))?;
        let skeleton = bvh::parse(&skeleton_text)
            .map_err(|e| other(e.in_file(&skeleton_path.display().to_string()).to_string()))?;
        let mean = crate::stages::dae_model::f64_column(
            &corpus_table(build, StageRef::of::<MotionStats>())?,
            "mean",
        )
        .map_err(|e| in_build(build, e))?;
        let posed = PosedSkeleton::new(skeleton, &render.motion_joints, mean)
            .map_err(|e| in_build(build, e))?;
        Ok(Self {
            build: build.to_path_buf(),
            ingest: built_params::<Ingest>(build)?,
            segment: built_params::<Segment>(build)?,
            audio: built_params::<AudioFeatures>(build)?,
            align: built_params::<Align>(build)?,
            text: built_params::<TextFeatures>(build)?,
            smoothing: built_params::<Predict>(build)?,
            render,
            lexicon,
            acoustic,
            embedder,
            dae,
            full,
            audio_only,
            posed,
        })
    }
}
