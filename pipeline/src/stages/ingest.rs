//! Stage `ingest`: corpus files -> table `recordings` (one shard per recording).

use std::collections::BTreeMap;

use gesture_core::InputError;
use gesture_core::Severity;
use gesture_core::ShardOutput;
use gesture_schemas::RECORDINGS;
use gesture_stages::tables::ingest::{self, IngestParams, RecordingSource, SourceFile};
use rayon::prelude::*;

use super::plan::SPLIT_LABEL;
use super::{
    CorpusIn, Ctx, Inputs, Output, Plan, PlannedShard, StageDef, StageRef, corpus_fingerprint,
};
use crate::engine::config::Config;
use crate::engine::hashes::blake3_hex;
use crate::engine::manifest::IssueRecord;
use crate::error::PipelineError;

#[derive(Default)]
pub struct Ingest;

/// The corpus files of a recording, as shard inputs.
const AUDIO: CorpusIn = CorpusIn("audio");
const MOTION: CorpusIn = CorpusIn("motion");
const TRANSCRIPT: CorpusIn = CorpusIn("transcript");
const FILES: [CorpusIn; 3] = [AUDIO, MOTION, TRANSCRIPT];
/// The layout's split file (BEAT2's `train_test_split.csv`), an input of
/// every shard: a change to it re-ingests, and so re-splits, the corpus.
const SPLIT_LIST: CorpusIn = CorpusIn("split_list");

impl StageDef for Ingest {
    type Params = IngestParams;
    const NAME: &'static str = "ingest";
    const VERSION: u32 = ingest::VERSION;
    const OUTPUT: Output = Output::Table(&RECORDINGS);
    const UPSTREAM: &'static [StageRef] = &[];

    fn params(config: &Config) -> IngestParams {
        config.ingest.clone()
    }

    fn plan(&self, ctx: &Ctx<'_>, _: &IngestParams) -> Result<Plan, PipelineError> {
        if ctx.memory.is_none() && !ctx.data_dir.is_dir() {
            return Err(PipelineError::NoCorpus {
                path: ctx.data_dir.clone(),
                hint: "; pass --data DIR or set paths.data in the config".into(),
            });
        }
        let files = ctx.corpus_files(3)?;
        let found = ingest::discover(&files);
        let split_list = found
            .split_file
            .as_ref()
            .map(|f| (f.clone(), corpus_fingerprint(ctx, f)));
        let mut warnings: Vec<IssueRecord> = Vec::new();
        match &found.split_file {
            // A malformed split file is one error here, not one per shard.
            Some(f) => {
                let text = ctx
                    .read_corpus_text(f)
                    .map_err(|e| PipelineError::Other(e.to_string()))?;
                ingest::parse_split_csv(f, &text)
                    .map_err(|e| PipelineError::Other(e.to_string()))?;
            }
            None if found.layout == ingest::Layout::Beat2 => {
                let e = gesture_core::InputError::new(format!(
                    "no {}: every recording's split comes from [ingest.split]'s rules",
                    ingest::BEAT2_SPLIT
                ));
                warnings.push(IssueRecord::new("corpus", Severity::Warning, None, &e));
            }
            None => {}
        }
        if found.recordings.is_empty() {
            return Err(PipelineError::Other(format!(
                "no recordings in {}: expected wave16k/NAME.wav (BEAT2 layout), Audio/NAME.wav (GENEA 2020 \
                 layout), Training_data/ and Test_data/ (release root), or NAME.wav files at the \
                 top level",
                ctx.data_dir.display()
            )));
        }
        let shards = found
            .recordings
            .into_par_iter()
            .map(|r| {
                let mut inputs = Inputs::default();
                let files = [Some(&r.audio), r.motion.as_ref(), r.transcript.as_ref()];
                for (name, f) in FILES.iter().zip(files) {
                    if let Some(f) = f {
                        inputs.corpus(name.0, f, corpus_fingerprint(ctx, f));
                    }
                }
                if let Some((f, fingerprint)) = &split_list {
                    inputs.corpus(SPLIT_LIST.0, f, fingerprint.clone());
                }
                PlannedShard { id: r.id, inputs }
            })
            .collect();
        warnings.extend(
            found
                .orphans
                .iter()
                .map(|(id, e)| IssueRecord::new(id, Severity::Warning, None, e)),
        );
        Ok(Plan { shards, warnings })
    }

    fn run(
        &self,
        ctx: &Ctx<'_>,
        params: &IngestParams,
        shard: &PlannedShard,
    ) -> Result<ShardOutput, InputError> {
        struct Read {
            path: String,
            bytes: Vec<u8>,
            blake3: String,
        }
        let read = |name: CorpusIn| -> Result<Option<Read>, InputError> {
            let Some(input) = shard.inputs.get(name.0) else {
                return Ok(None);
            };
            let rel = shard.inputs.corpus_path(name).unwrap_or_default();
            let bytes = ctx.read_corpus(rel)?;
            let blake3 = blake3_hex(&bytes);
            if input.fingerprint != format!("{rel}:{blake3}") {
                return Err(InputError::new("file changed during the run; run again").in_file(rel));
            }
            Ok(Some(Read {
                path: rel.to_string(),
                bytes,
                blake3,
            }))
        };
        let audio =
            read(AUDIO)?.ok_or_else(|| InputError::new("internal: ingest shard without audio"))?;
        let motion = read(MOTION)?;
        let transcript = read(TRANSCRIPT)?;
        let listed = match read(SPLIT_LIST)? {
            Some(f) => {
                let text = String::from_utf8_lossy(&f.bytes);
                ingest::parse_split_csv(&f.path, &text)?
                    .get(&shard.id)
                    .copied()
            }
            None => None,
        };
        fn src_of(f: &Read) -> SourceFile<'_> {
            SourceFile {
                path: &f.path,
                bytes: &f.bytes,
                blake3: &f.blake3,
            }
        }
        let src = RecordingSource {
            id: &shard.id,
            subset: ingest::subset_of(&audio.path),
            listed_split: listed,
            audio: src_of(&audio),
            motion: motion.as_ref().map(src_of),
            transcript: transcript.as_ref().map(src_of),
        };
        ingest::ingest_recording(&src, params)
    }

    fn labels(&self, out: &ShardOutput) -> BTreeMap<String, String> {
        use arrow_array::{Array, StringArray};
        out.batch
            .column_by_name("split")
            .and_then(|c| c.as_any().downcast_ref::<StringArray>())
            .filter(|c| c.len() == 1 && !c.is_null(0))
            .map(|c| BTreeMap::from([(SPLIT_LABEL.to_string(), c.value(0).to_string())]))
            .unwrap_or_default()
    }

    fn summary(&self, stats: &BTreeMap<String, f64>) -> String {
        ingest::summary(stats)
    }
}
