//! `gesture`: build a speech-gesture dataset, train the NECTEC GENEA-2020
//! model on it, and render BVH.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use gesture_eval::preview::PreviewParams;
use gesture_pipeline::PipelineError;
use gesture_pipeline::commands::{convert, inspect, preview, synthesize, tools};
use gesture_pipeline::engine::config::Config;
use gesture_pipeline::engine::fsutil::absolute;
use gesture_pipeline::engine::graph::Selection;
use gesture_pipeline::engine::hashes::FileHashes;
use gesture_pipeline::engine::progress::Progress;
use gesture_pipeline::engine::runner;
use gesture_pipeline::engine::status;
use gesture_pipeline::stages::Ctx;
use gesture_pipeline::stages::Output;
use gesture_pipeline::stages::registry::pipeline;

mod cli;
mod report;
use cli::{Cli, Command, Paths};
use report::print_run_summary;

/// Exit status of a run that finished but left failed shards.
const EXIT_FAILED_SHARDS: u8 = 1;
/// Exit status of an error that stopped the command.
const EXIT_ERROR: u8 = 2;
/// Exit status when another run holds the build folder (EX_TEMPFAIL).
const EXIT_BUSY: u8 = 75;

fn main() -> ExitCode {
    gesture_nn::models::keep_freed_memory();
    let cli = Cli::parse();
    match dispatch(cli.command) {
        Ok(code) => ExitCode::from(code),
        Err(e) => {
            eprintln!("error: {e:#}");
            let busy = e
                .downcast_ref::<PipelineError>()
                .is_some_and(|p| matches!(p, PipelineError::Busy { .. }));
            ExitCode::from(if busy { EXIT_BUSY } else { EXIT_ERROR })
        }
    }
}

fn load(paths: &Paths) -> anyhow::Result<Config> {
    let mut config = Config::layered(paths.config.as_deref(), paths.data.as_deref())?;
    if let Some(b) = &paths.build {
        config.paths.build = b.clone();
    }
    Ok(config)
}

fn context<'a>(config: &'a Config, hashes: &'a FileHashes) -> Ctx<'a> {
    Ctx::new(
        absolute(&config.paths.data),
        absolute(&config.paths.build),
        hashes,
    )
}

fn dispatch(command: Command) -> anyhow::Result<u8> {
    match command {
        Command::Run {
            paths,
            until,
            only,
            wait,
        } => {
            let config = load(&paths)?;
            let hashes = FileHashes::open(&absolute(&config.paths.build));
            let ctx = context(&config, &hashes);
            let graph = pipeline(&config);
            let sel = Selection { until, only };
            let reports = runner::run(&ctx, &graph, &sel, wait, Progress::auto())?;
            Ok(print_run_summary(&ctx, &reports))
        }
        Command::Graph { dot } => {
            let graph = pipeline(&Config::default());
            print!(
                "{}",
                if dot {
                    graph.render_dot()
                } else {
                    graph.render_text()
                }
            );
            Ok(0)
        }
        Command::Models { names } => {
            for m in gesture_pipeline::stages::models::models() {
                if names {
                    println!("{}", m.system);
                } else {
                    let (artifact, doc) = match m.stage.output {
                        Output::Artifact(a) => (a.name, a.doc),
                        Output::Table(t) => (t.name, t.doc),
                    };
                    println!("{}\t{}/{artifact}\t{doc}", m.system, m.stage.name);
                }
            }
            Ok(0)
        }
        Command::Status { paths } => {
            let config = load(&paths)?;
            let hashes = FileHashes::open(&absolute(&config.paths.build));
            let ctx = context(&config, &hashes);
            let st = status::status(&ctx, &pipeline(&config));
            // Saving the hash cache only spares the next command re-reading files.
            let _ = hashes.save();
            print!("{}", status::render(&st));
            Ok(0)
        }
        Command::Inspect {
            target,
            head,
            build,
            layout,
            config,
        } => {
            if layout {
                if target != "text_features" {
                    anyhow::bail!("--layout describes the vectorised text_features; got {target}");
                }
                let config = Config::layered(config.as_deref(), None)?;
                print!("{}", inspect::layout(&config));
                return Ok(0);
            }
            let path = inspect::resolve(&target, &build)?;
            print!(
                "{}",
                inspect::inspect(&path, head)
                    .with_context(|| format!("inspecting {}", path.display()))?
            );
            Ok(0)
        }
        Command::Bvh2features {
            input,
            output,
            fps,
            joints,
        } => {
            let fps = match fps.as_str() {
                "source" => None,
                n => Some(n.parse::<f64>().ok().filter(|f| *f > 0.0).ok_or_else(|| {
                    anyhow::anyhow!("--fps must be a positive number or `source`, got '{n}'")
                })?),
            };
            eprintln!("{}", tools::bvh_to_features(&input, &output, fps, joints)?);
            Ok(0)
        }
        Command::Features2bvh {
            input,
            skeleton,
            output,
            fps,
            smooth,
            sentence,
            reference_pose,
            mean_pose,
            dae,
        } => {
            let smooth = smooth
                .map(|s| {
                    let parts: Vec<Option<usize>> =
                        s.split(',').map(|x| x.trim().parse().ok()).collect();
                    match parts.as_slice() {
                        [Some(w), Some(o)] => Ok((*w, *o)),
                        _ => Err(anyhow::anyhow!(
                            "--smooth takes WINDOW,ORDER such as 9,3, got '{s}'"
                        )),
                    }
                })
                .transpose()?;
            let job = tools::Features2Bvh {
                input: &input,
                skeleton: &skeleton,
                output: &output,
                fps,
                smooth,
                sentence: sentence.as_deref(),
                reference_pose,
                mean_pose,
                dae: dae.as_deref(),
            };
            eprintln!("{}", tools::features_to_bvh(&job)?);
            Ok(0)
        }
        Command::Embed {
            text,
            file,
            output,
            model,
            config,
        } => {
            let config = Config::load(config.as_deref())?;
            let dir = model.unwrap_or_else(|| {
                gesture_pipeline::stages::spacy_model::spacy_model_dir(&config.embeddings)
            });
            let texts = match (text, file) {
                (Some(t), _) => vec![t],
                (None, Some(f)) => std::fs::read_to_string(&f)
                    .with_context(|| format!("reading {}", f.display()))?
                    .lines()
                    .filter(|l| !l.trim().is_empty())
                    .map(String::from)
                    .collect(),
                (None, None) => anyhow::bail!("give --text or --file"),
            };
            let report = gesture_pipeline::commands::embeddings::embed_texts(
                &dir,
                &texts,
                output.as_deref(),
            )?;
            if output.is_some() {
                eprintln!("{report}");
            } else {
                println!("{report}");
            }
            Ok(0)
        }
        Command::Evaluate(args) => {
            print!(
                "{}",
                gesture_pipeline::commands::evaluate::evaluate(&args.job()?)?
            );
            Ok(0)
        }
        Command::DaeEval {
            build,
            dae,
            split,
            json,
        } => {
            let dir = dae.unwrap_or_else(|| gesture_pipeline::stages::dae_model::model_dir(&build));
            let report = gesture_pipeline::commands::dae_eval::evaluate(&build, &dir, &split)?;
            println!(
                "{}",
                if json {
                    report.to_json()
                } else {
                    report.to_text()
                }
            );
            Ok(0)
        }
        Command::AudioFeatures {
            input,
            output,
            fps,
            config,
        } => {
            if fps != 20 && fps != 100 {
                anyhow::bail!("--fps must be 20 or 100, got {fps}");
            }
            let config = Config::layered(config.as_deref(), None)?;
            eprintln!(
                "{}",
                tools::audio_features_file(
                    &input,
                    &output,
                    f64::from(fps),
                    &config.audio_features
                )?
            );
            Ok(0)
        }
        Command::Align {
            audio,
            transcript,
            output,
            model,
            train_on,
            build,
            lexicon,
            no_adapt,
            scores,
        } => {
            let mut config = Config::layered(None, train_on.as_deref())?;
            if no_adapt {
                config.align.adapt_passes = 0;
                config.align.mean_adapt_passes = 0;
            }
            let model_dir = match (model, train_on) {
                (Some(m), _) => m,
                (None, Some(data)) => {
                    let name = data
                        .file_name()
                        .and_then(|n| n.to_str())
                        .unwrap_or("corpus");
                    let mut config = Config::layered(None, Some(&data))?;
                    config.paths.data = data.clone();
                    config.paths.build =
                        build.unwrap_or_else(|| PathBuf::from(format!("build/align-{name}")));
                    let hashes = FileHashes::open(&absolute(&config.paths.build));
                    let ctx = context(&config, &hashes);
                    let sel = Selection {
                        until: Some("align_model".into()),
                        only: None,
                    };
                    let reports =
                        runner::run(&ctx, &pipeline(&config), &sel, false, Progress::auto())?;
                    print_run_summary(&ctx, &reports);
                    gesture_pipeline::stages::align_model::model_dir(&ctx.build_dir)
                }
                (None, None) => anyhow::bail!(
                    "give --model PATH (e.g. build/align_model/acoustic_model, trained by `gesture run --until align_model`) or --train-on DATA"
                ),
            };
            let model = gesture_pipeline::commands::align_tools::load_model(&model_dir)?;
            eprintln!(
                "{}",
                gesture_pipeline::commands::align_tools::align_file(
                    &audio,
                    &transcript,
                    &output,
                    &model,
                    lexicon.as_deref(),
                    &config.align,
                    scores
                )?
            );
            Ok(0)
        }
        Command::AlignEval {
            build,
            textgrids,
            reference,
        } => {
            use gesture_pipeline::commands::align_tools::{Hypothesis, align_eval};
            let dir = build.join("align").join("alignments");
            let hyp = match &textgrids {
                Some(t) => Hypothesis::TextGrids(t),
                None => Hypothesis::Table(&dir),
            };
            print!("{}", align_eval(hyp, &reference)?);
            Ok(0)
        }
        Command::BenchStep {
            model,
            lstm,
            batch,
            steps,
            warmup,
            json,
        } => {
            println!(
                "{}",
                tools::bench_step(
                    &model,
                    &lstm,
                    batch as usize,
                    steps as usize,
                    warmup as usize,
                    json
                )?
            );
            Ok(0)
        }
        Command::Convert {
            input,
            output,
            body_model,
            like,
        } => {
            let report = convert::convert(&input, &output, body_model.as_deref(), like.as_deref())?;
            eprintln!("{report}");
            Ok(0)
        }
        Command::DemoMotion { data } => {
            eprintln!("{}", tools::demo_motion(&data)?);
            Ok(0)
        }
        Command::Synthesize {
            audio,
            transcript,
            text,
            build,
            output,
            preview,
            textgrid,
            repeat,
            on_mismatch,
            model,
            samples,
            seed,
        } => {
            let words = match (transcript, text) {
                (Some(t), _) => synthesize::Words::Transcript(t),
                (None, Some(t)) => synthesize::Words::Text(t),
                (None, None) => synthesize::Words::None,
            };
            let request = synthesize::Request {
                audio,
                words,
                build,
                output,
                preview,
                textgrid,
                repeat,
                on_mismatch,
                model,
                samples,
                seed,
            };
            print!("{}", synthesize::command(&request)?);
            Ok(0)
        }
        Command::Preview {
            input,
            compare,
            body_model,
            audio,
            words,
            output,
            labels,
            fps,
            start,
            end,
            frames,
        } => {
            let files: Vec<PathBuf> = std::iter::once(input).chain(compare).collect();
            let body = body_model
                .map(|b| convert::load_body_model(&b))
                .transpose()?;
            let motions = preview::read_labelled(&files, &labels, body.as_ref())?;
            let request = preview::Request {
                motions,
                audio: audio
                    .as_ref()
                    .map(|a| std::fs::read(a).with_context(|| a.display().to_string()))
                    .transpose()?,
                audio_path: audio,
                words: words
                    .map(|w| preview::read_words(&w))
                    .transpose()?
                    .unwrap_or_default(),
                params: PreviewParams {
                    fps,
                    start_s: start,
                    end_s: end,
                    sheet_frames: frames as usize,
                    ..PreviewParams::default()
                },
            };
            println!("{}", preview::write(&request, &output)?);
            Ok(0)
        }
        Command::Schema { table, markdown } => {
            report::print_schema(table, markdown)?;
            Ok(0)
        }
    }
}
