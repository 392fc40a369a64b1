//! The `gesture` command line: subcommands, their arguments and help.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand};

#[derive(Parser)]
#[command(
    name = "gesture",
    version,
    about = "Speech-driven gesture generation: dataset build, training and rendering (NECTEC GENEA 2020)"
)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Args, Clone)]
pub struct Paths {
    /// Config file (TOML); default: the built-in data/gesture.toml.
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Corpus folder (overrides paths.data).
    #[arg(long, value_name = "DIR")]
    pub data: Option<PathBuf>,
    /// Build folder (overrides paths.build).
    #[arg(long, value_name = "DIR")]
    pub build: Option<PathBuf>,
}

#[derive(Subcommand)]
pub enum Command {
    /// Run the stages whose inputs, params or code changed, and only those.
    Run {
        #[command(flatten)]
        paths: Paths,
        /// Run STAGE and the stages it depends on, only.
        #[arg(long, value_name = "STAGE", conflicts_with = "only")]
        until: Option<String>,
        /// Run only STAGE, on the upstream outputs as they are.
        #[arg(long, value_name = "STAGE")]
        only: Option<String>,
        /// Wait for another run on the same build folder instead of exiting.
        #[arg(long)]
        wait: bool,
    },
    /// Print the stage graph: each stage, what it writes and reads.
    Graph {
        /// Print Graphviz dot instead of text.
        #[arg(long)]
        dot: bool,
    },
    /// List the model registry: each model's stage, artifact and what it is.
    Models {
        /// Print the stage names alone, one per line (the Makefile's `train`).
        #[arg(long)]
        names: bool,
    },
    /// Show every stage as up to date or stale, and why.
    Status {
        #[command(flatten)]
        paths: Paths,
    },
    /// Print schema, row count and first rows of a table or Parquet file.
    Inspect {
        /// A Parquet file, a table folder, a table name (sentences) or STAGE/_failures.
        target: String,
        /// Rows to print.
        #[arg(long, default_value_t = 5, value_name = "N")]
        head: usize,
        /// Build folder to look table names up in.
        #[arg(long, value_name = "DIR", default_value = "build")]
        build: PathBuf,
        /// For text_features: name every dimension of the model's input
        /// vector, in order, with its group (`[model] inputs` of --config).
        #[arg(long)]
        layout: bool,
        /// Config file for --layout (default: the built-in data/gesture.toml).
        #[arg(long, value_name = "FILE", requires = "layout")]
        config: Option<PathBuf>,
    },
    /// One BVH or SMPL-X / SMPL-H .npz file to a motion table (exponential maps, one row per
    /// frame, with time).
    Bvh2features {
        /// Input BVH or .npz.
        input: PathBuf,
        /// Output Parquet file.
        #[arg(short, long)]
        output: PathBuf,
        /// Frame rate of the features: a number, or `source` for the BVH's own rate.
        #[arg(long, default_value = "20")]
        fps: String,
        /// Joints, comma-separated (default: the paper's 15 upper-body joints; for an .npz
        /// their 13 smplx equivalents).
        #[arg(long, value_delimiter = ',')]
        joints: Option<Vec<String>>,
    },
    /// SMPL-X / SMPL-H motion (.npz) to BVH on the body's own skeleton, or BVH back to .npz.
    Convert {
        /// Input: an SMPL-X / SMPL-H .npz (BEAT2, AMASS) or a BVH.
        input: PathBuf,
        /// Output: .bvh for an .npz input, .npz for a BVH input.
        #[arg(short, long)]
        output: PathBuf,
        /// The body model (the smplx package's .npz: v_template, shapedirs, J_regressor,
        /// kintree_table) whose rest joints an .npz -> .bvh conversion needs.
        #[arg(long)]
        body_model: Option<PathBuf>,
        /// For .bvh -> .npz: a motion file of the same body whose keys, dtypes and
        /// per-frame values (betas, expressions, ...) the output keeps.
        #[arg(long)]
        like: Option<PathBuf>,
    },
    /// A motion table back to BVH on a reference skeleton.
    Features2bvh {
        /// Input Parquet motion table (from bvh2features, the motion stage or predictions).
        input: PathBuf,
        /// BVH whose hierarchy (and, unless --reference-pose, first frame) the output uses;
        /// or an SMPL-X / SMPL-H .npz, whose keys, dtypes and rate an .npz output keeps.
        #[arg(long)]
        skeleton: PathBuf,
        /// Output BVH (.npz for an .npz skeleton).
        #[arg(short, long)]
        output: PathBuf,
        /// Output frame rate (default: the skeleton file's rate).
        #[arg(long)]
        fps: Option<f64>,
        /// Savitzky-Golay smoothing WINDOW,ORDER at the features' rate (e.g. 9,3).
        #[arg(long, value_name = "WINDOW,ORDER")]
        smooth: Option<String>,
        /// Sentence to render when the table holds several.
        #[arg(long)]
        sentence: Option<String>,
        /// BVH whose first frame gives every channel the features do not drive (default: the skeleton file).
        #[arg(long)]
        reference_pose: Option<PathBuf>,
        /// Take the mean pose over the reference's frames instead of its first frame.
        #[arg(long)]
        mean_pose: bool,
        /// The input holds DAE codes (a dae_codes or predictions file): decode them with
        /// this DAE artifact folder (e.g. build/dae_model/dae).
        #[arg(long, value_name = "MODEL_DIR")]
        dae: Option<PathBuf>,
    },
    /// The GENEA objective measures (average jerk and acceleration, speed-histogram
    /// Hellinger distance, CCA, and with an encoder the FGD) and the GENEA Leaderboard's
    /// FD_g, FD_k, var_k and L1-div of systems' BVH or .npz against natural motion, by
    /// file stem.
    Evaluate(EvaluateArgs),
    /// Reconstruction quality of a DAE on a split of the built motion table:
    /// R^2 of the exp-map values and geodesic angle error per joint.
    DaeEval {
        /// Build folder holding motion and dae_model.
        #[arg(long, default_value = "build")]
        build: PathBuf,
        /// DAE artifact folder (default: <build>/dae_model/dae).
        #[arg(long, value_name = "MODEL_DIR")]
        dae: Option<PathBuf>,
        /// Split to evaluate: train | dev | test.
        #[arg(long, default_value = "dev")]
        split: String,
        /// Print JSON instead of a table.
        #[arg(long)]
        json: bool,
    },
    /// One WAV file to an audio feature table (MFCC, F0, energy, deltas; one row per frame, with time).
    AudioFeatures {
        /// Input WAV.
        input: PathBuf,
        /// Output Parquet file.
        #[arg(short, long)]
        output: PathBuf,
        /// Frame rate: 20 (the model rate, 5-frame means) or 100 (the analysis frames).
        #[arg(long, default_value_t = 20)]
        fps: u32,
        /// Config whose [audio_features] section to use (default: the built-in one).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// Time training steps (forward, backward, Adam) of the paper's networks on random
    /// inputs of the paper's shapes, on the default CPU backend; prints the median step
    /// time, to compare backends and machines.
    BenchStep {
        /// bilstm (31-frame windows of 412 inputs -> 40) or dae (45-325-40-325-45, fine-tuning).
        #[arg(long, default_value = "bilstm", value_parser = ["bilstm", "dae"])]
        model: String,
        /// The BiLSTM's layers: auto (fused on the CPU backend) or unfused (per-step tensor ops).
        #[arg(long, default_value = "auto", value_parser = ["auto", "unfused"])]
        lstm: String,
        /// Windows (bilstm) or frames (dae) per step.
        #[arg(long, default_value_t = 128, value_parser = clap::value_parser!(u64).range(1..))]
        batch: u64,
        /// Timed steps, after `--warmup` untimed ones.
        #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(1..))]
        steps: u64,
        #[arg(long, default_value_t = 3)]
        warmup: u64,
        /// One JSON line (system, model, batch, steps, step_ms, min_ms, max_ms) instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Generate the demo corpus's procedural motion (Motion/*.bvh) from its exact alignments and audio.
    DemoMotion {
        /// Corpus folder with Audio/, Transcripts/ and Alignments/.
        #[arg(default_value = "data/demo")]
        data: PathBuf,
    },
    /// Align one audio file to its transcript (word and phone times) and write a TextGrid.
    Align {
        /// Input WAV.
        audio: PathBuf,
        /// Transcript: plain text (.txt) or any form ingest reads (Google STT JSON, TextGrid, TSV, ...).
        transcript: PathBuf,
        /// Output TextGrid (long text form, tiers words and phones).
        #[arg(short, long)]
        output: PathBuf,
        /// Acoustic model: a folder holding acoustic_model.json (e.g. <build>/align_model/acoustic_model) or the file.
        #[arg(long, value_name = "PATH", conflicts_with = "train_on")]
        model: Option<PathBuf>,
        /// Train the model on this corpus first (`gesture run --until align_model` into --build).
        #[arg(long, value_name = "DATA")]
        train_on: Option<PathBuf>,
        /// Build folder for --train-on (default: build/align-<corpus folder name>).
        #[arg(long, value_name = "DIR")]
        build: Option<PathBuf>,
        /// Extra pronunciations (CMUdict format) that replace CMUdict's.
        #[arg(long, value_name = "FILE")]
        lexicon: Option<PathBuf>,
        /// Align once with the model as it is: no adaptation to the file's speaker (fMLLR, MLLR).
        #[arg(long)]
        no_adapt: bool,
        /// Print each utterance's transcript cost (nats per frame below a free phone loop), its
        /// untranscribed speech (the filler, speech inside silences, their share of the speech
        /// heard), its longest phone, and `mismatch:` with the reasons when it does not fit.
        #[arg(long)]
        scores: bool,
    },
    /// Score a build's alignments (or a folder of TextGrids) against reference TextGrids (<DIR>/<recording_id>.TextGrid).
    AlignEval {
        /// Build folder holding align/alignments/.
        #[arg(long, value_name = "DIR", default_value = "build")]
        build: PathBuf,
        /// Score these TextGrids (<DIR>/<recording_id>.TextGrid) instead of a build.
        #[arg(long, value_name = "DIR")]
        textgrids: Option<PathBuf>,
        /// Folder of reference TextGrids.
        #[arg(long, value_name = "DIR")]
        reference: PathBuf,
    },
    /// The spaCy tokens and 96-D tok2vec vectors of a text (the word embeddings' source).
    Embed {
        /// The text to embed.
        #[arg(long, conflicts_with = "file", required_unless_present = "file")]
        text: Option<String>,
        /// Embed each line of FILE as a text of its own (prints the speed).
        #[arg(long, value_name = "FILE")]
        file: Option<PathBuf>,
        /// Write the tokens and vectors as Parquet instead of printing them.
        #[arg(short, long, value_name = "OUT.parquet")]
        output: Option<PathBuf>,
        /// spaCy model folder (default: [embeddings] spacy_model, else the one `make models` unpacks).
        #[arg(long, value_name = "DIR")]
        model: Option<PathBuf>,
        /// Config whose [embeddings] section to use (default: the built-in one).
        #[arg(long)]
        config: Option<PathBuf>,
    },
    /// New speech to motion with a trained build: align the words (if any), extract the
    /// features, predict, decode, smooth and render one BVH of the audio's length.
    Synthesize {
        /// Input WAV (any rate, mono or several channels).
        audio: PathBuf,
        /// The words: any transcript form ingest reads (Google STT JSON, TextGrid, TSV,
        /// plain .txt); untimed words are aligned over the whole audio.
        #[arg(long, value_name = "FILE", conflicts_with = "text")]
        transcript: Option<PathBuf>,
        /// The words as plain text. With neither, the audio-only model predicts.
        #[arg(long)]
        text: Option<String>,
        /// A build folder trained by `gesture run` (its models, statistics and params).
        #[arg(long, value_name = "DIR", default_value = "build")]
        build: PathBuf,
        /// Output BVH.
        #[arg(short, long)]
        output: PathBuf,
        /// Also write a preview of the motion (.gif, .png or, with ffmpeg, .mp4 with the sound).
        #[arg(long, value_name = "FILE")]
        preview: Option<PathBuf>,
        /// Also write the alignment as a TextGrid (words and phones).
        #[arg(long, value_name = "FILE")]
        textgrid: Option<PathBuf>,
        /// Synthesize N times and report the median time (models loaded once; a benchmark).
        #[arg(long, default_value_t = 1, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
        repeat: u32,
        /// A sentence whose words do not fit the audio (the aligner's mismatch tests) is left
        /// out: its frames take the mean pose, or with audio-only the audio-only model's motion
        /// (a build trained with the "audio_only" ablation).
        #[arg(long, value_enum, default_value = "mean-pose")]
        on_mismatch: gesture_pipeline::commands::synthesize::OnMismatch,
        /// The model to render, by its system name (`gesture models`; default: the
        /// paper's `model`, and without words the audio-only model).
        #[arg(long, value_name = "NAME")]
        model: Option<String>,
        /// Samples of a generative model (e.g. flow): K > 1 writes OUT_s1.bvh ... OUT_sK.bvh
        /// (and the preview likewise).
        #[arg(long, default_value_t = 1, value_name = "K", value_parser = clap::value_parser!(u64).range(1..))]
        samples: u64,
        /// The sampling seed of a generative model (default: the model's own, which the
        /// pipeline's predictions use); sample k of seed S is the same on every run.
        #[arg(long, value_name = "S")]
        seed: Option<u64>,
    },
    /// Pictures of motion: stick figures (front and side views) of one or more BVH files
    /// side by side, over a timeline of the words and the audio's loudness.
    Preview {
        /// BVH file to show (first, labelled by its file name), or an SMPL-X / SMPL-H .npz.
        input: PathBuf,
        /// More BVH (or .npz) files beside it (predicted, ablations, ...).
        #[arg(long, value_name = "BVH")]
        compare: Vec<PathBuf>,
        /// The body model (the smplx package's .npz) that places an .npz's joints.
        #[arg(long)]
        body_model: Option<PathBuf>,
        /// The WAV file: its loudness on the timeline, and the sound of an MP4.
        #[arg(long, value_name = "WAV")]
        audio: Option<PathBuf>,
        /// Timed words for the timeline: a TextGrid (gesture align, synthesize --textgrid)
        /// or a timed transcript (Google STT JSON, TSV, ...).
        #[arg(long, value_name = "FILE")]
        words: Option<PathBuf>,
        /// Output: .gif (animation), .png (contact sheet) or .mp4 (needs ffmpeg).
        #[arg(short, long)]
        output: PathBuf,
        /// The figures' labels, comma-separated, in order (default: the file names).
        #[arg(long, value_delimiter = ',')]
        labels: Vec<String>,
        /// Frames per second of the animation.
        #[arg(long, default_value_t = 10.0)]
        fps: f64,
        /// First time shown, s.
        #[arg(long, default_value_t = 0.0)]
        start: f64,
        /// Last time shown, s (default: the end of the longest motion).
        #[arg(long)]
        end: Option<f64>,
        /// Frames of a PNG contact sheet.
        #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u64).range(1..=64))]
        frames: u64,
    },
    /// Print the dataset format: every table, or one table's columns.
    Schema {
        /// Table name; all tables when omitted.
        table: Option<String>,
        /// Print the whole format as Markdown (schemas/README.md).
        #[arg(long)]
        markdown: bool,
    },
}

/// `gesture evaluate`'s arguments.
#[derive(Args)]
pub struct EvaluateArgs {
    /// Folder of natural-motion BVH files (the reference).
    #[arg(long)]
    pub reference: PathBuf,
    /// A system to score: NAME=FOLDER of BVH files named as the reference's (repeatable).
    #[arg(long = "system", value_name = "NAME=DIR")]
    pub systems: Vec<String>,
    /// Report folder: metrics.parquet, report.md and the PNG plots.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Frame rate the positions are resampled to (the 2020 scripts: 20).
    #[arg(long, default_value_t = 20.0)]
    pub fps: f64,
    /// Joints, comma-separated (default: the GENEA 2020 set of 14; for .npz its 12
    /// smplx equivalents, data/smpl.toml's).
    #[arg(long, value_delimiter = ',')]
    pub joints: Option<Vec<String>>,
    /// Joints whose speeds make the histogram
    /// (default: RightHand,LeftHand; right_wrist,left_wrist for .npz).
    #[arg(long, value_delimiter = ',')]
    pub speed_joints: Option<Vec<String>>,
    /// Upper end of the speed histogram, cm/s (1 cm/s bins).
    #[arg(long, default_value_t = 59.0)]
    pub max_speed: f64,
    /// `genea2020`: the Hellinger distance on the 2020 script's own histogram
    /// ((LeftHand + RightHand) / all joints, per bin).
    #[arg(long, value_parser = ["genea2020"])]
    pub compat: Option<String>,
    /// Also write the positions as OUTPUT/positions/SYSTEM/STEM.npy (the 2020 scripts' input).
    #[arg(long)]
    pub save_positions: bool,
    /// The body model (the smplx package's .npz) that places the joints of .npz folders;
    /// without it an npz evaluation has the rotation measures only.
    #[arg(long)]
    pub body_model: Option<PathBuf>,
    /// An FGD encoder artifact folder (a build's fgd_model/fgd, trained by `gesture run`):
    /// adds the Frechet Gesture Distance. Its joints and frame rate must be the evaluation's.
    #[arg(long, value_name = "MODEL_DIR")]
    pub fgd_encoder: Option<PathBuf>,
    /// Frames between the FGD's window starts (0: half a window, as the
    /// reference's system table; 1: its per-sequence table).
    #[arg(long, default_value_t = 0)]
    pub fgd_stride: usize,
    /// Skip the PNG plots.
    #[arg(long)]
    pub no_plots: bool,
    /// Folder of speech as STEM.wav (any rate; resampled to 16 kHz): adds BC, the
    /// two-way beat score and the mismatch test.
    #[arg(long)]
    pub audio: Option<PathBuf>,
    /// Bootstrap draws of every interval.
    #[arg(long, default_value_t = 1000)]
    pub replicates: usize,
    /// Seed of the bootstrap draws.
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
}

impl EvaluateArgs {
    /// The evaluation these arguments ask for.
    pub fn job(self) -> anyhow::Result<gesture_pipeline::commands::evaluate::Evaluation> {
        let systems = self
            .systems
            .iter()
            .map(|s| match s.split_once('=') {
                Some((name, dir)) if !name.is_empty() && name != "natural" => {
                    Ok((name.to_string(), PathBuf::from(dir)))
                }
                _ => Err(anyhow::anyhow!(
                    "--system takes NAME=DIR (NAME not 'natural'), got '{s}'"
                )),
            })
            .collect::<anyhow::Result<Vec<_>>>()?;
        if !self.fps.is_finite() || self.fps <= 0.0 {
            anyhow::bail!("--fps must be positive, got {}", self.fps);
        }
        if self.replicates < 40 {
            anyhow::bail!(
                "--replicates must be at least 40 (for a 95% interval), got {}",
                self.replicates
            );
        }
        let (default_joints, default_speed) =
            gesture_pipeline::commands::evaluate::default_joints(&self.reference);
        Ok(gesture_pipeline::commands::evaluate::Evaluation {
            reference: self.reference,
            systems,
            out: self.output,
            fps: self.fps,
            joints: self.joints.unwrap_or(default_joints),
            speed_joints: self.speed_joints.unwrap_or(default_speed),
            max_speed: self.max_speed,
            genea2020: self.compat.is_some(),
            save_positions: self.save_positions,
            body_model: self.body_model,
            fgd_encoder: self.fgd_encoder,
            fgd_stride: self.fgd_stride,
            plots: !self.no_plots,
            audio: self.audio,
            replicates: self.replicates,
            seed: self.seed,
        })
    }
}
