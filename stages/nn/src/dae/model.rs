//! A fitted DAE: network config, joints, scaling and weights, with the two
//! maps the pipeline needs (exp maps -> codes, codes -> exp maps).

use burn::tensor::{Tensor, TensorData};
use serde::{Deserialize, Serialize};

use super::scaling::Scaling;
use crate::models::dae::{Dae, DaeConfig};
use crate::models::floats;
use crate::models::weights::Weights;
use gesture_core::error::InputError;

/// What a `dae_model` artifact holds (config.json + weights.json).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DaeModel {
    pub config: DaeConfig,
    /// Joints in the order of the exp-map values, 3 per joint.
    pub joints: Vec<String>,
    pub scaling: Scaling,
    #[serde(skip)]
    pub weights: Weights,
}

/// Rows per forward pass (bounds memory on long recordings).
const CHUNK: usize = 8192;

impl DaeModel {
    /// The burn network, on the CPU without autodiff.
    pub fn network(&self) -> Result<Dae, InputError> {
        self.config
            .build(&self.weights, &crate::models::cpu())
            .map_err(|e| InputError::at("weights.json", e.to_string()))
    }

    /// Check that `width`-wide rows (e.g. a codes file's) fit `expected`.
    fn check_width(&self, what: &str, width: usize, expected: usize) -> Result<(), InputError> {
        if width != expected {
            return Err(InputError::at(
                what,
                format!("{width} values per row, the DAE model has {expected}"),
            ));
        }
        Ok(())
    }

    /// Run `f` over `rows` (`width` wide) in chunks, concatenating its rows.
    fn map_rows(rows: &[f32], width: usize, f: impl Fn(Tensor<2>) -> Tensor<2>) -> Vec<f32> {
        let device = crate::models::cpu();
        let mut out = Vec::new();
        for chunk in rows.chunks(CHUNK * width.max(1)) {
            let n = chunk.len() / width;
            let x = Tensor::from_data(TensorData::new(chunk.to_vec(), [n, width]), &device);
            out.extend(floats(f(x).into_data()));
        }
        out
    }

    /// Exp maps (rad, row-major, 3 per joint) -> codes.
    pub fn encode(&self, expmaps: &[f32]) -> Result<Vec<f32>, InputError> {
        let net = self.network()?;
        let w = self.config.input;
        if !expmaps.len().is_multiple_of(w) {
            return Err(InputError::at(
                "expmap",
                format!("values are not rows of {w}"),
            ));
        }
        Ok(Self::map_rows(&self.scaling.apply(expmaps), w, |x| {
            net.encode(x)
        }))
    }

    /// Codes (row-major, `config.code` wide) -> exp maps (rad).
    pub fn decode(&self, codes: &[f32], width: usize) -> Result<Vec<f32>, InputError> {
        self.check_width("code", width, self.config.code)?;
        let net = self.network()?;
        let scaled = Self::map_rows(codes, width, |c| net.decode(c));
        Ok(self.scaling.invert(&scaled))
    }

    /// Exp maps through the whole network (encode then decode).
    pub fn reconstruct(&self, expmaps: &[f32]) -> Result<Vec<f32>, InputError> {
        let codes = self.encode(expmaps)?;
        self.decode(&codes, self.config.code)
    }

    /// Check that these are the joints of the motion the model is applied to.
    pub fn check_joints(&self, joints: &[String], table: &str) -> Result<(), InputError> {
        if joints != self.joints {
            return Err(InputError::at(
                format!("{table} gesture.joints"),
                format!(
                    "joints [{}] differ from the DAE model's [{}]",
                    joints.join(","),
                    self.joints.join(",")
                ),
            ));
        }
        Ok(())
    }

    /// config.json: everything but the weights.
    pub fn config_json(&self) -> Vec<u8> {
        crate::models::weights::config_json(self)
    }

    /// The model from an artifact's config.json and weights.json bytes.
    pub fn from_files(config: &[u8], weights: &[u8]) -> Result<Self, InputError> {
        let (mut m, w): (DaeModel, _) = crate::models::weights::model_from_files(config, weights)?;
        m.weights = w;
        m.network().map_err(|e| e.in_file("weights.json"))?;
        Ok(m)
    }
}
