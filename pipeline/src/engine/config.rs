//! The run configuration: paths and every stage's typed params, from TOML.

use std::path::{Path, PathBuf};

use gesture_align::AlignParams;
use gesture_eval::eval::EvaluateParams;
use gesture_motion::motion::MotionParams;
use gesture_motion::motion::render::RenderParams;
use gesture_nn::dae::DaeParams;
use gesture_nn::flow_model::FlowParams;
use gesture_nn::gesture::GestureParams;
use gesture_nn::gesture::predict::SmoothingParams;
use gesture_nn::ridge::RidgeParams;
use gesture_signal::audio::AudioParams;
use gesture_stages::tables::ingest::IngestParams;
use gesture_stages::tables::lexicon_table::LexiconParams;
use gesture_stages::tables::segment::SegmentParams;
use gesture_stages::tables::text_features::TextFeaturesParams;
use gesture_stages::tables::word_embeddings::EmbeddingsParams;
use serde::{Deserialize, Serialize};

use crate::error::PipelineError;

/// The default config, `data/gesture.toml`, built into the binary so that
/// `gesture` works from any folder.
pub const DEFAULT_CONFIG: &str = include_str!("../../../data/gesture.toml");

/// The SMPL-X / SMPL-H layer, `data/smpl.toml`: the joint names under the
/// smplx package's names, over the default for a corpus of `.npz` motion.
pub const SMPL_CONFIG: &str = include_str!("../../../data/smpl.toml");

/// Whether the corpus folder's motion is SMPL-family `.npz`: the motion
/// files that ingest's discovery picks (the same layouts and case rules;
/// of a BVH and an npz of one name the BVH) are npz, for at least one
/// recording. A folder that cannot be listed is not.
pub fn corpus_is_smpl(data_dir: &Path) -> bool {
    let Ok(files) = crate::engine::fsutil::list_files(data_dir, 3) else {
        return false;
    };
    gesture_stages::tables::ingest::discover(&files)
        .recordings
        .iter()
        .filter_map(|r| r.motion.as_deref())
        .any(gesture_motion::source::is_npz)
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Paths {
    pub data: PathBuf,
    pub build: PathBuf,
}

impl Default for Paths {
    fn default() -> Self {
        Self {
            data: "data/demo".into(),
            build: "build".into(),
        }
    }
}

#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    pub paths: Paths,
    pub ingest: IngestParams,
    pub segment: SegmentParams,
    pub motion: MotionParams,
    pub audio_features: AudioParams,
    pub lexicon: LexiconParams,
    pub embeddings: EmbeddingsParams,
    pub align: AlignParams,
    pub text_features: TextFeaturesParams,
    pub dae: DaeParams,
    pub model: GestureParams,
    pub ridge: RidgeParams,
    pub flow: FlowParams,
    pub smoothing: SmoothingParams,
    pub render: RenderParams,
    pub evaluate: EvaluateParams,
}

impl Config {
    /// Parse TOML; `origin` names the file in errors.
    pub fn from_toml(text: &str, origin: &str) -> Result<Self, PipelineError> {
        toml::from_str(text).map_err(|e| PipelineError::Config {
            origin: origin.to_string(),
            message: e.to_string(),
        })
    }

    /// `path` when given, else the built-in default.
    pub fn load(path: Option<&Path>) -> Result<Self, PipelineError> {
        match path {
            None => Self::from_toml(DEFAULT_CONFIG, "built-in data/gesture.toml"),
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|e| PipelineError::Io {
                    path: p.to_path_buf(),
                    source: e,
                })?;
                Self::from_toml(&text, &p.display().to_string())
            }
        }
    }
}

/// Name of a corpus folder's own settings (e.g. its split rules), layered
/// between the built-in default and the user's `--config`.
pub const CORPUS_CONFIG: &str = "corpus.toml";

/// `over`'s keys replace `base`'s, tables merged key by key.
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

fn table(text: &str, origin: &str) -> Result<toml::Table, PipelineError> {
    // Parse as a Config first, so that a typo is reported against its own file.
    Config::from_toml(text, origin)?;
    toml::from_str(text).map_err(|e| PipelineError::Config {
        origin: origin.to_string(),
        message: e.to_string(),
    })
}

impl Config {
    /// The configuration a run uses: the built-in default, then (for a corpus
    /// of SMPL-X / SMPL-H `.npz` motion, [`corpus_is_smpl`]) the built-in
    /// [`SMPL_CONFIG`], then the corpus
    /// folder's `corpus.toml` (all but `[paths]`), then the user's file, each
    /// key of a later layer replacing the earlier one; `data` (from `--data`)
    /// overrides the corpus folder.
    pub fn layered(user: Option<&Path>, data: Option<&Path>) -> Result<Self, PipelineError> {
        let mut base = table(DEFAULT_CONFIG, "built-in data/gesture.toml")?;
        let user_table = match user {
            None => None,
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(PipelineError::io(p))?;
                Some(table(&text, &p.display().to_string())?)
            }
        };
        let mut probe = base.clone();
        if let Some(u) = &user_table {
            merge(&mut probe, u.clone());
        }
        let probe: Config =
            toml::Value::Table(probe)
                .try_into()
                .map_err(|e: toml::de::Error| PipelineError::Config {
                    origin: "merged config".into(),
                    message: e.to_string(),
                })?;
        let data_dir = data.map(Path::to_path_buf).unwrap_or(probe.paths.data);
        if corpus_is_smpl(&data_dir) {
            merge(&mut base, table(SMPL_CONFIG, "built-in data/smpl.toml")?);
        }
        let corpus_file = data_dir.join(CORPUS_CONFIG);
        if corpus_file.is_file() {
            let text =
                std::fs::read_to_string(&corpus_file).map_err(PipelineError::io(&corpus_file))?;
            let mut corpus = table(&text, &corpus_file.display().to_string())?;
            corpus.remove("paths");
            merge(&mut base, corpus);
        }
        if let Some(u) = user_table {
            merge(&mut base, u);
        }
        let mut config: Config =
            toml::Value::Table(base)
                .try_into()
                .map_err(|e: toml::de::Error| PipelineError::Config {
                    origin: "merged config".into(),
                    message: e.to_string(),
                })?;
        config.paths.data = data_dir;
        Ok(config)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_default_is_the_code_default() {
        // data/gesture.toml documents the defaults; it must not drift from them.
        assert_eq!(Config::load(None).unwrap(), Config::default());
    }

    #[test]
    fn corpus_settings_sit_between_the_default_and_the_user() {
        let d = tempfile::tempdir().unwrap();
        std::fs::write(d.path().join(CORPUS_CONFIG), "[ingest.split]\ntest = [\"Recording_007\"]\n[segment]\nfps = 30.0\n[paths]\nbuild = \"ignored\"\n").unwrap();
        let c = Config::layered(None, Some(d.path())).unwrap();
        assert_eq!(c.ingest.split.test, ["Recording_007"]);
        assert_eq!(c.ingest.split.dev, ["Recording_001"]);
        assert_eq!(c.segment.fps, 30.0);
        assert_eq!(c.paths.build, Path::new("build"));
        let user = d.path().join("user.toml");
        std::fs::write(&user, "[segment]\nfps = 25.0\n").unwrap();
        let c = Config::layered(Some(&user), Some(d.path())).unwrap();
        assert_eq!((c.segment.fps, c.ingest.split.test.len()), (25.0, 1));
        std::fs::write(d.path().join(CORPUS_CONFIG), "[segment]\nfsp = 1\n").unwrap();
        let e = Config::layered(None, Some(d.path()))
            .unwrap_err()
            .to_string();
        assert!(e.contains("corpus.toml") && e.contains("fsp"), "{e}");
    }

    #[test]
    fn an_smpl_corpus_takes_the_smplx_joint_names_under_its_own_settings() {
        let d = tempfile::tempdir().unwrap();
        let c = Config::layered(None, Some(d.path())).unwrap();
        assert_eq!(c.motion.joints, Config::default().motion.joints);
        std::fs::create_dir(d.path().join("smplxflame_30")).unwrap();
        std::fs::create_dir(d.path().join("wave16k")).unwrap();
        std::fs::write(d.path().join("wave16k/a.wav"), b"").unwrap();
        assert!(!corpus_is_smpl(d.path()), "audio without motion");
        std::fs::write(d.path().join("smplxflame_30/a.npz"), b"").unwrap();
        assert!(corpus_is_smpl(d.path()));
        let c = Config::layered(None, Some(d.path())).unwrap();
        let upper: Vec<String> = gesture_motion::smpl::grid::UPPER_BODY
            .map(String::from)
            .to_vec();
        assert_eq!(c.motion.joints, upper);
        assert_eq!(c.evaluate.speed_joints, ["right_wrist", "left_wrist"]);
        assert!(
            c.evaluate
                .joints
                .iter()
                .all(|j| j == "pelvis" || upper.contains(j))
        );
        std::fs::write(
            d.path().join(CORPUS_CONFIG),
            "[motion]\njoints = [\"neck\"]\n",
        )
        .unwrap();
        let c = Config::layered(None, Some(d.path())).unwrap();
        assert_eq!(c.motion.joints, ["neck"]);
        // A BVH corpus with a stray npz stays a BVH corpus; an npz of its own is not.
        let g = tempfile::tempdir().unwrap();
        for dir in ["Audio", "Motion"] {
            std::fs::create_dir(g.path().join(dir)).unwrap();
        }
        std::fs::write(g.path().join("Audio/a.wav"), b"").unwrap();
        std::fs::write(g.path().join("Motion/a.bvh"), b"").unwrap();
        std::fs::write(g.path().join("Motion/a.NPZ"), b"").unwrap();
        assert!(!corpus_is_smpl(g.path()));
        std::fs::write(g.path().join("Audio/b.wav"), b"").unwrap();
        std::fs::write(g.path().join("Motion/b.NPZ"), b"").unwrap();
        assert!(corpus_is_smpl(g.path()));
    }

    #[test]
    fn partial_configs_take_defaults_and_typos_are_named() {
        let c = Config::from_toml("[segment]\nfps = 30.0\n", "x.toml").unwrap();
        assert_eq!(c.segment.fps, 30.0);
        assert_eq!(c.ingest, IngestParams::default());
        let e = Config::from_toml("[segment]\nfsp = 30.0\n", "x.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("x.toml") && e.contains("fsp"), "{e}");
    }
}
