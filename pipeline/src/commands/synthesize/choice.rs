//! `gesture synthesize --model NAME --samples K --seed S`: which of the
//! build's models is rendered, and which sample a generative one gives.
//!
//! The model is picked by rebinding render to its system (as the
//! audio-only model is for speech without words); the sample by rebinding
//! predict to its [`Draw`]. Each sample is one whole synthesis (the
//! alignment and features are made again: simple, and a few percent of
//! the time for a short utterance; see the README's performance table).

use gesture_nn::gesture::predict::Draw;
use gesture_text::layout::Group;

use super::Synthesizer;
use super::build::{in_build, other, output_dir};
use super::load::rebind;
use crate::error::PipelineError;
use crate::stages::StageDef;
use crate::stages::models::{RENDERED, models};
use crate::stages::predict::Predict;
use crate::stages::render::Render;

/// The model a synthesis renders, when not the paper's.
pub(super) struct Chosen {
    pub system: &'static str,
    /// Render bound to render it.
    pub render: Box<dyn crate::stages::Stage>,
    /// Whether it reads the audio alone (it can move speech without words).
    pub audio_only: bool,
    /// Whether its samples differ by seed.
    pub sampled: bool,
}

impl Synthesizer {
    /// Render model `name` (a system of the registry the build fitted;
    /// `gesture models` lists them) instead of the paper's.
    pub fn choose_model(&mut self, name: &str) -> Result<(), PipelineError> {
        let names: Vec<&str> = models().iter().map(|m| m.system).collect();
        let entry = models().iter().find(|m| m.system == name).ok_or_else(|| {
            other(format!(
                "--model {name}: no such model; the registry has {}",
                names.join(", ")
            ))
        })?;
        let dir = output_dir(&self.build, entry.stage);
        if !dir.is_dir() {
            return Err(other(format!(
                "--model {name}: {} has not fitted it (no {}): turn it on in the config and run \
                 `gesture run --until {} --build {}`",
                self.build.display(),
                dir.display(),
                entry.stage.name,
                self.build.display()
            )));
        }
        let model = (entry.load)(&dir).map_err(|e| in_build(&self.build, e))?;
        if name == RENDERED.system {
            self.chosen = None;
            return Ok(());
        }
        let render = self.stage(Render::NAME);
        let mut params = render.params().clone();
        params["system"] = entry.system.into();
        let render = rebind(&self.build, render, &params)?;
        self.chosen = Some(Chosen {
            system: entry.system,
            render,
            audio_only: model.inputs().iter().all(|g| *g == Group::Audio),
            sampled: model.is_sampled(),
        });
        Ok(())
    }

    /// Whether the model rendered gives different samples by seed.
    pub fn is_sampled(&self) -> bool {
        self.chosen.as_ref().is_some_and(|c| c.sampled)
    }

    /// Give sample `sample` under `seed` (None: the model's own) from now
    /// on, at the build's sampling steps (a deterministic model ignores it).
    pub fn set_draw(&mut self, seed: Option<u64>, sample: u64) -> Result<(), PipelineError> {
        let at = self
            .stages
            .iter()
            .position(|s| s.name() == Predict::NAME)
            .expect("predict is in the synthesis subgraph");
        let mut params = self.stages[at].params().clone();
        let mut draw: Draw = serde_json::from_value(params["draw"].clone())
            .map_err(|e| other(format!("the build's predict params: {e}")))?;
        (draw.seed, draw.sample) = (seed, sample);
        params["draw"] = serde_json::to_value(&draw).expect("a draw serialises");
        self.stages[at] = rebind(&self.build, self.stages[at].as_ref(), &params)?;
        Ok(())
    }
}
