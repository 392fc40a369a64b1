//! Signal processing on plain sample arrays: audio features (resampling,
//! MFCC, YIN pitch, deltas) and Savitzky-Golay smoothing.
//!
//! Owns: the DSP and its numerical conventions (python_speech_features,
//! scipy). Must not touch tables, files or file formats: callers decode the
//! audio (`formats::wav`) and put the frames into tables
//! (`tables::audio_features`). Uses only [`gesture_core::error`].

pub mod audio;
pub mod savgol;
