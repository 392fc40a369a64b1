//! Named weight arrays: how every model in this crate is saved, loaded,
//! checkpointed and compared. Our own small format (JSON, one entry per
//! tensor, sorted by name) rather than burn's records, because burn's
//! records carry random parameter ids and so never repeat byte for byte.

use std::collections::BTreeMap;

use serde::{Deserialize, Serialize};

/// One tensor: its shape and its values, row-major.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Array {
    pub shape: Vec<usize>,
    pub values: Vec<f32>,
}

/// Every tensor of a model by name (`enc1.weight`, `enc1.bias`, ...).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Weights(pub BTreeMap<String, Array>);

/// A weights file that does not fit the model it is loaded into.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WeightsError {
    #[error("no tensor `{0}`")]
    Missing(String),
    #[error("tensor `{name}` has shape {found:?}, the model expects {expected:?}")]
    Shape {
        name: String,
        found: Vec<usize>,
        expected: Vec<usize>,
    },
    #[error("tensor `{0}` holds NaN or infinite values")]
    NotFinite(String),
    #[error("not a weights file: {0}")]
    Parse(String),
}

impl Weights {
    pub fn insert(&mut self, name: String, shape: Vec<usize>, values: Vec<f32>) {
        self.0.insert(name, Array { shape, values });
    }

    /// Tensor `name`'s values, checked to have `shape` and finite values.
    pub fn get(&self, name: &str, shape: &[usize]) -> Result<&[f32], WeightsError> {
        let a = self
            .0
            .get(name)
            .ok_or_else(|| WeightsError::Missing(name.to_string()))?;
        if a.shape != shape || a.values.len() != shape.iter().product::<usize>() {
            return Err(WeightsError::Shape {
                name: name.to_string(),
                found: a.shape.clone(),
                expected: shape.to_vec(),
            });
        }
        if a.values.iter().any(|v| !v.is_finite()) {
            return Err(WeightsError::NotFinite(name.to_string()));
        }
        Ok(&a.values)
    }

    /// Largest absolute difference to `other` over tensors of both (infinite
    /// when their names or shapes differ).
    pub fn max_abs_diff(&self, other: &Weights) -> f32 {
        if self.0.keys().ne(other.0.keys()) {
            return f32::INFINITY;
        }
        let mut worst = 0.0f32;
        for (a, b) in self.0.values().zip(other.0.values()) {
            if a.shape != b.shape {
                return f32::INFINITY;
            }
            for (x, y) in a.values.iter().zip(&b.values) {
                worst = worst.max((x - y).abs());
            }
        }
        worst
    }

    pub fn to_json(&self) -> Vec<u8> {
        let mut out = serde_json::to_vec(self).expect("weights serialise");
        out.push(b'\n');
        out
    }

    pub fn from_json(bytes: &[u8]) -> Result<Self, WeightsError> {
        serde_json::from_slice(bytes).map_err(|e| WeightsError::Parse(e.to_string()))
    }
}

/// A fitted model's config.json: everything but the weights, pretty JSON.
pub fn config_json<M: Serialize>(model: &M) -> Vec<u8> {
    let mut out = serde_json::to_vec_pretty(model).expect("model config serialises");
    out.push(b'\n');
    out
}

/// A fitted model and its weights from config.json (the model itself, or
/// wrapped with provenance fields under "model", as artifacts write it) and
/// weights.json; errors name the file.
pub fn model_from_files<M: serde::de::DeserializeOwned>(
    config: &[u8],
    weights: &[u8],
) -> Result<(M, Weights), gesture_core::error::InputError> {
    use gesture_core::error::InputError;
    let bad = |e: serde_json::Error| InputError::new(e.to_string()).in_file("config.json");
    let mut value: serde_json::Value = serde_json::from_slice(config).map_err(bad)?;
    if let Some(inner) = value.get_mut("model") {
        value = inner.take();
    }
    let model: M = serde_json::from_value(value).map_err(bad)?;
    let weights = Weights::from_json(weights)
        .map_err(|e| InputError::new(e.to_string()).in_file("weights.json"))?;
    Ok((model, weights))
}
