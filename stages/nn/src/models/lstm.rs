//! One LSTM direction's weights: the module both the per-step network
//! ([`super::bilstm`], which also holds its step) and the fused layer
//! ([`super::fused`]) read, kept below both.

use burn::module::Module;
use burn::nn::Linear;

/// One LSTM direction: input projection (with the bias) and recurrent
/// projection, gates in PyTorch's order i, f, g, o.
#[derive(Module, Debug)]
pub struct Lstm {
    pub ih: Linear,
    pub hh: Linear,
}
