//! The run configuration: paths and every stage's typed params, from TOML.

use std::path::{Path, PathBuf};

use gesture_stages::ingest::IngestParams;
use gesture_stages::motion::MotionParams;
use gesture_stages::segment::SegmentParams;
use serde::{Deserialize, Serialize};

use crate::error::PipelineError;

/// The default config, `data/gesture.toml`, built into the binary so that
/// `gesture` works from any folder.
pub const DEFAULT_CONFIG: &str = include_str!("../../data/gesture.toml");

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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_committed_default_is_the_code_default() {
        // data/gesture.toml documents the defaults; it must not drift from them.
        assert_eq!(Config::load(None).unwrap(), Config::default());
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
