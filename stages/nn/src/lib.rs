//! Neural networks on burn and the fits that use them.
//!
//! Owns: [`models`] (burn modules: the DAE, the FGD encoder, the gesture
//! BiLSTM, the flow-matching network, the fused LSTM and dense layers, the
//! weights format, the training loop), [`dae`] (the motion representation: scaling, the DAE's training
//! task, encode/decode, `dae_codes`), [`gesture`] (the gesture model's
//! params, windows, fit and prediction), [`flow_model`] (the flow
//! generator's params, windows, fit and seeded sampling), [`ridge`] (the linear baseline)
//! and [`step_bench`] (training-step timing).
//!
//! Builds on `gesture-core`, `gesture-motion` (rotations), `gesture-signal`
//! (smoothing) and `gesture-text` (the vectoriser). May not touch: files,
//! the evaluation, the aligner. Inside: `models` uses only `gesture-core`;
//! `dae` builds on `models`; `gesture` on both; `flow_model` on `models` and `gesture`
//! (rows, standardisation, the predictor trait); `ridge` on `models` (weights) and `gesture`
//! (rows, the predictor trait); `step_bench` on `models`, `dae`, `gesture`.

pub mod dae;
pub mod flow_model;
pub mod gesture;
pub mod models;
pub mod ridge;
pub mod step_bench;
