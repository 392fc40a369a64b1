//! Loading a build for synthesis: the registry's stages from the corpus
//! files to `render`, each bound to the params that stage of the build ran
//! with (its manifest), and what synthesis's own steps read.

use std::collections::BTreeSet;
use std::path::Path;

use gesture_align::model::AcousticModel;
use gesture_lexicon::Lexicon;
use gesture_stages::tables::lexicon_table::LexiconParams;
use gesture_text::layout::Group;

use crate::engine::config::Config;
use crate::engine::fit::Artifact;
use crate::engine::memory;
use crate::error::PipelineError;
use crate::stages::align::Align;
use crate::stages::align_model::AlignModel;
use crate::stages::audio_features::AudioFeatures;
use crate::stages::ingest::Ingest;
use crate::stages::lexicon::LexiconStage;
use crate::stages::models::{RENDERED, models};
use crate::stages::predict::Predict;
use crate::stages::registry::pipeline;
use crate::stages::render::{REFERENCE_NPZ, Render, SKELETON_FILE};
use crate::stages::segment::Segment;
use crate::stages::{Stage, StageDef, StageRef};

use super::build::{
    artifact, built_params, built_params_json, in_build, missing, other, output_dir,
};
use super::{Synthesizer, in_memory};

impl Synthesizer {
    /// Load the stages, params and fitted models of `build`.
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
        let acoustic = AcousticModel::load(&artifact(build, StageRef::of::<AlignModel>())?)
            .map_err(|e| in_build(build, e))?;
        artifact(build, RENDERED.stage)?;
        let render_dir = artifact(build, StageRef::of::<Render>())?;
        // A BVH build's skeleton, else an SMPL build's one-frame reference take.
        let skeleton_path = render_dir.join(SKELETON_FILE);
        let npz_path = render_dir.join(REFERENCE_NPZ);
        let (name, path) = if skeleton_path.is_file() || !npz_path.is_file() {
            (SKELETON_FILE, skeleton_path)
        } else {
            (REFERENCE_NPZ, npz_path)
        };
        let bytes = std::fs::read(&path)
            .map_err(|_| missing(build, Render::NAME, "render skeleton", &path))?;
        let skeleton = (in_memory(name), bytes);

        // The registry's subgraph, each stage bound to the build's params;
        // render draws on the skeleton the build's render wrote.
        let graph = pipeline(&Config::default());
        let mut stages = Vec::new();
        for stage in memory::subgraph(&graph, Render::NAME, &BTreeSet::new())? {
            let mut params = built_params_json(build, stage.as_ref())?;
            if stage.name() == Render::NAME {
                params["render"]["reference"] = skeleton.0.clone().into();
            }
            // One sample per synthesis (`--samples` draws each on its own).
            if stage.name() == Predict::NAME {
                params["samples"] = 1.into();
            }
            stages.push(rebind(build, stage, &params)?);
        }
        // For speech without words: the first model of the registry that this
        // build fitted and that reads the audio alone (the audio-only
        // ablation, when `[model] ablations` names it); a broken one is an error.
        let mut audio_only = None;
        for entry in models() {
            if entry.system != RENDERED.system && output_dir(build, entry.stage).is_dir() {
                let model = (entry.load)(&output_dir(build, entry.stage))
                    .map_err(|e| in_build(build, e))?;
                if model.inputs().iter().all(|g| *g == Group::Audio) {
                    audio_only = Some(entry.system);
                    break;
                }
            }
        }
        let render_audio_only = match audio_only {
            Some(system) => {
                let render = stages
                    .iter()
                    .find(|s| s.name() == Render::NAME)
                    .expect("render is the subgraph's target");
                let mut params = render.params().clone();
                params["system"] = system.into();
                Some(rebind(build, render.as_ref(), &params)?)
            }
            None => None,
        };
        Ok(Self {
            build: build.to_path_buf(),
            ingest: built_params::<Ingest>(build)?,
            segment: built_params::<Segment>(build)?,
            audio: built_params::<AudioFeatures>(build)?,
            align: built_params::<Align>(build)?,
            lexicon,
            acoustic,
            skeleton,
            stages,
            audio_only: audio_only.zip(render_audio_only),
            chosen: None,
        })
    }
}

/// `stage` bound to `params`; an error names the build's manifest.
pub(super) fn rebind(
    build: &Path,
    stage: &dyn Stage,
    params: &serde_json::Value,
) -> Result<Box<dyn Stage>, PipelineError> {
    stage.rebind(params).map_err(|e| PipelineError::Manifest {
        path: stage.as_ref().manifest_in(build),
        message: format!("params: {e} (built by another version of gesture?)"),
    })
}
