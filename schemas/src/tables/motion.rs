//! The motion tables and what the models make of them: motion, its statistics, DAE codes, predictions, training logs, metrics.

use super::*;

pub const MOTION: TableDef = TableDef {
    name: "motion",
    version: 1,
    status: TableStatus::Stable,
    stage: "motion",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "Exponential maps of the selected joints (paper 2.3), slerp-resampled from the BVH to \
          the frame grid; the Parquet metadata gesture.joints lists the joints in order",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "expmap",
            list_f32,
            false,
            "rad",
            "Local rotation of each selected joint as axis * angle (x, y, z), joint-major in motion.joints order: 45 values for the paper's 15 joints; continuous over the recording (no 2 pi jumps)",
        ),
        col(
            "root_position",
            f32x3,
            false,
            "cm",
            "Root joint translation (OFFSET + position channels), kept for completeness: the features are hip-centric",
        ),
        col(
            "root_rotation",
            f32x3,
            false,
            "rad",
            "Root joint rotation as an exponential map, kept for completeness",
        ),
    ],
};

pub const MOTION_STATS: TableDef = TableDef {
    name: "motion_stats",
    version: 1,
    status: TableStatus::Stable,
    stage: "motion_stats",
    grain: "one row per expmap dimension",
    sharding: "one shard for the corpus (all.parquet)",
    doc: "Normalisation statistics of motion.expmap over the frames of the training split",
    columns: &[
        col(
            "dim",
            i32_,
            false,
            "",
            "Dimension of motion.expmap, 0-based",
        ),
        col("joint", utf8, false, "", "Joint the dimension belongs to"),
        col(
            "axis",
            utf8,
            false,
            "",
            "x | y | z component of the exponential map",
        ),
        col("mean", f64_, false, "rad", "Mean over train frames"),
        col(
            "std",
            f64_,
            false,
            "rad",
            "Population standard deviation over train frames",
        ),
        col(
            "frames",
            i64_,
            false,
            "frames",
            "Train frames the statistics are computed over",
        ),
    ],
};

pub const DAE_CODES: TableDef = TableDef {
    name: "dae_codes",
    version: 3,
    status: TableStatus::Draft,
    stage: "dae_codes",
    grain: "one row per (sentence, frame)",
    sharding: "one shard per recording",
    doc: "Bottleneck codes of the denoising autoencoder (40-D in the paper): the model's motion target. \
          The width is a param, recorded in the file metadata `gesture.code_width`",
    columns: &[
        RECORDING_ID,
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "code",
            list_f32,
            false,
            "",
            "DAE bottleneck activation (tanh, in [-1, 1]); `gesture.code_width` values",
        ),
        col(
            "recon_error",
            f32_,
            false,
            "rad",
            "Geodesic angle between the frame's rotations and their reconstruction (encode then decode), mean over joints",
        ),
    ],
};

pub const PREDICTIONS: TableDef = TableDef {
    name: "predictions",
    version: 3,
    status: TableStatus::Draft,
    stage: "predict",
    grain: "one row per (model, sentence, frame)",
    sharding: "one shard per recording",
    doc: "The gesture models' predictions for every frame of every aligned sentence (all \
          splits, and recordings without motion): the DAE code and its decoded, smoothed \
          exponential maps. Widths follow the params: `gesture.code_width` and \
          `gesture.joints` in the file metadata",
    columns: &[
        RECORDING_ID,
        col(
            "model",
            utf8,
            false,
            "",
            "Which model (a system of the model registry, `gesture models`): model (all inputs), an ablation (model_audio_only | model_text_only | model_no_embedding), ridge, flow; a generative model's further samples (`[model] samples`) as <model>_s2, <model>_s3, ...",
        ),
        SENTENCE_ID,
        FRAME,
        FRAME_TIME,
        col(
            "code",
            list_f32,
            false,
            "",
            "Predicted DAE code; `gesture.code_width` values",
        ),
        col(
            "expmap",
            list_f32,
            false,
            "rad",
            "Decoded exponential maps, Savitzky-Golay smoothed along the sentence (`[smoothing]`): (x, y, z) per joint of `gesture.joints`",
        ),
    ],
};

pub const TRAINING_LOG: TableDef = TableDef {
    name: "training_log",
    version: 2,
    status: TableStatus::Draft,
    stage: "train",
    grain: "one row per (model, phase, epoch)",
    sharding: "one shard per model",
    doc: "Loss curves of every training run. No wall-clock times: the log is promised \
          byte-identical; wall time goes to the console and the stage's `_timings.json`",
    columns: &[
        col("model", utf8, false, "", "dae | blstm"),
        col(
            "phase",
            utf8,
            false,
            "",
            "dae: pretrain1 (outer layers) | pretrain2 (inner layers) | finetune; blstm: train",
        ),
        col("epoch", i32_, false, "", "Epoch, 1-based"),
        col("train_loss", f64_, false, "MSE", "Mean training loss"),
        col("val_loss", f64_, true, "MSE", "Validation loss"),
        col("learning_rate", f64_, false, "", "Learning rate"),
        col(
            "best",
            bool_,
            false,
            "",
            "Whether the model was saved at this epoch",
        ),
    ],
};

pub const METRICS: TableDef = TableDef {
    name: "metrics",
    version: 3,
    status: TableStatus::Draft,
    stage: "evaluate",
    grain: "one row per (system, sequence, metric), plus one per (system, metric) over all sequences",
    sharding: "one shard for the corpus",
    doc: "Objective measures of generated motion against natural motion (the GENEA 2020 \
          numerical evaluation): average jerk and acceleration, Hellinger distance of speed \
          histograms, canonical correlation",
    columns: &[
        col(
            "system",
            utf8,
            false,
            "",
            "What was scored: natural, a system's name, mean_pose, mismatched, ...",
        ),
        col(
            "split",
            utf8,
            true,
            "",
            "dev | test in the pipeline; null for folders scored by `gesture evaluate`",
        ),
        col(
            "sequence",
            utf8,
            true,
            "",
            "Sequence (BVH file stem or recording id); null for a value over all sequences",
        ),
        col(
            "metric",
            utf8,
            false,
            "",
            "aj | aa (mean over joints) | hellinger_speed (wrists) | cca | fgd | fgd_raw | fd_g | \
             fd_k | var_k | l1_div | bc_a2m | bc_m2a | beat_precision | beat_recall | \
             mismatch_win | beat_timing | code_mse | ...",
        ),
        col("value", f64_, false, "(see unit)", "Value"),
        col(
            "unit",
            utf8,
            false,
            "",
            "Unit of value: cm/s^3, cm/s^2, rad^2, m, or empty for unitless measures",
        ),
        col(
            "low",
            f64_,
            true,
            "(see unit)",
            "Lower end of the 95% percentile bootstrap interval of an overall value (B draws of \
             natural motion's sequences, seeded; see the README's evaluation protocol); null \
             for per-sequence rows and measures without one",
        ),
        col(
            "high",
            f64_,
            true,
            "(see unit)",
            "Upper end of the same interval",
        ),
    ],
};
