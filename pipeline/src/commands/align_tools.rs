//! `gesture align` (one audio file + transcript -> TextGrid) and
//! `gesture align-eval` (a build's alignments against reference TextGrids).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use arrow_array::{Array, Float64Array, StringArray};
use gesture_align::AlignParams;
use gesture_align::model::AcousticModel;
use gesture_align::score::{BoundaryErrors, Span, boundary_errors};
use gesture_align::textgrids::{tier_spans, to_textgrid};
use gesture_core::InputError;
use gesture_formats::{textgrid, transcript, wav};
use gesture_lexicon::{Lexicon, normalise};
use gesture_stages::tables::lexicon_table::{Pronouncer, words_table};
use gesture_stages::tables::segment::SentenceWords;

use crate::engine::fit::Artifact;
use crate::engine::fsutil::write_atomic;
use crate::engine::parquet_io;
use crate::error::PipelineError;

fn input_error(path: &Path, e: InputError) -> PipelineError {
    PipelineError::Other(e.in_file(&path.display().to_string()).to_string())
}

/// Read a saved acoustic model: the artifact folder (through its
/// [`Artifact`] loader, as every stage reads it), or a model file itself.
pub fn load_model(path: &Path) -> Result<AcousticModel, PipelineError> {
    let loaded = if path.is_dir() {
        <AcousticModel as Artifact>::load(path)
    } else {
        std::fs::read_to_string(path)
            .map_err(|e| InputError::new(format!("{}: {e}", path.display())))
            .and_then(|text| {
                AcousticModel::from_json(&text)
                    .map_err(|m| InputError::new(format!("{}: {m}", path.display())))
            })
    };
    loaded.map_err(|e| {
        PipelineError::Other(format!(
            "cannot read the acoustic model: {e}; train one with `gesture run --until align_model` (it is saved in <build>/align_model/acoustic_model/) or pass --train-on DATA"
        ))
    })
}

/// Align one audio file to its transcript with `model`, writing a TextGrid.
/// Timed transcripts are aligned segment by segment (Google STT results);
/// untimed ones (plain text) as one utterance over the whole audio. The
/// message says what was aligned; with `scores`, one line per utterance
/// with its transcript cost and untranscribed speech.
pub fn align_file(
    audio: &Path,
    transcript_path: &Path,
    output: &Path,
    model: &AcousticModel,
    user_lexicon: Option<&Path>,
    params: &AlignParams,
    scores: bool,
) -> Result<String, PipelineError> {
    let bytes = std::fs::read(audio).map_err(PipelineError::io(audio))?;
    let (samples, rate) = wav::read_mono(&bytes).map_err(|e| input_error(audio, e))?;
    let tbytes = std::fs::read(transcript_path).map_err(PipelineError::io(transcript_path))?;
    let name = transcript_path.display().to_string();
    let t = transcript::parse(&name, &tbytes).map_err(|e| input_error(transcript_path, e))?;
    let user_text = user_lexicon
        .map(|p| std::fs::read_to_string(p).map_err(PipelineError::io(p)))
        .transpose()?;
    let user_name = user_lexicon
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let lexicon = Lexicon::new(user_text.as_deref().map(|t| (t, user_name.as_str())))
        .map_err(|e| PipelineError::Other(e.to_string()))?;
    let tokens: Vec<String> = t.words().map(|w| w.word.clone()).collect();
    if tokens.is_empty() {
        return Err(PipelineError::Other(format!(
            "{name}: no words to align (an empty transcript)"
        )));
    }
    let lex = words_table(&tokens, &lexicon).map_err(|e| input_error(transcript_path, e))?;
    let pron = Pronouncer::from_table(&lex.batch).map_err(|e| input_error(transcript_path, e))?;
    let stem = audio
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("audio");
    let timed = t.words().all(|w| w.start_s.is_some() && w.end_s.is_some());
    let rows: Vec<SentenceWords> = if timed {
        t.segments
            .iter()
            .filter(|s| !s.words.is_empty())
            .enumerate()
            .map(|(i, s)| SentenceWords {
                sentence_id: format!("{stem}_s{i:04}"),
                span: Some((
                    s.words[0].start_s.unwrap_or(0.0),
                    s.words[s.words.len() - 1].end_s.unwrap_or(0.0),
                )),
                words: s.words.iter().map(|w| w.word.clone()).collect(),
            })
            .collect()
    } else {
        vec![SentenceWords {
            sentence_id: format!("{stem}_s0000"),
            span: None,
            words: tokens.clone(),
        }]
    };
    let input = gesture_align::recording_input(stem, &rows, &samples, rate, &pron, params)
        .map_err(|e| input_error(audio, e))?;
    let sorted = gesture_align::Sorted::new(
        &input,
        gesture_align::align_recording(&input, model, params),
    );
    // Poor fits are kept (the user asked for this file), but said.
    let warnings: Vec<String> = sorted.poor_fit_warning(params).into_iter().collect();
    let mut problems: Vec<String> = sorted
        .failed
        .iter()
        .map(|(id, why)| format!("{id}: {why}"))
        .collect();
    let done = sorted.aligned;
    problems.extend(input.issues.iter().map(|i| i.error.to_string()));
    if done.is_empty() {
        return Err(PipelineError::Other(format!(
            "{}: nothing could be aligned: {}",
            audio.display(),
            problems.join("; ")
        )));
    }
    let duration = samples.len() as f64 / f64::from(rate);
    let tg = to_textgrid(&done, duration);
    write_atomic(output, textgrid::write_long(&tg).as_bytes())?;
    let words: usize = done
        .iter()
        .map(|s| s.words.iter().filter(|w| w.token.is_some()).count())
        .sum();
    let mut msg = format!(
        "{}: {words} words in {} utterance(s) aligned over {duration:.2} s -> {}",
        audio.display(),
        done.len(),
        output.display()
    );
    if scores {
        for a in &done {
            let _ = write!(
                msg,
                "\n  score: {} transcript_cost {:.3} nats/frame, untranscribed {:.2} s, speech in \
                 silence {:.2} s of {:.2} s heard, untranscribed share {:.3}, longest phone {:.2} s, \
                 order ratio {}, misfit {:.3}",
                a.sentence_id,
                a.transcript_cost,
                a.untranscribed_s,
                a.speech_in_silence_s,
                a.heard_speech_s,
                a.untranscribed_share(),
                a.longest_phone_s(),
                a.order_ratio()
                    .map_or("-".to_string(), |r| format!("{r:.3}")),
                gesture_align::misfit(a, params)
            );
            let why = gesture_align::mismatch_reasons(a, params);
            if !why.is_empty() {
                let _ = write!(msg, "\n    mismatch: {}", why.join("; "));
            }
        }
    }
    for p in problems {
        let _ = write!(msg, "\n  not aligned: {p}");
    }
    for w in warnings {
        let _ = write!(msg, "\n  warning: {w}");
    }
    Ok(msg)
}

/// A recording's (words, phones) spans.
type Tiers = (Vec<Span>, Vec<Span>);

/// Each recording's word and phone spans in an alignments table, silences left out.
fn table_spans(dir: &Path) -> Result<BTreeMap<String, Tiers>, PipelineError> {
    let mut out: BTreeMap<String, Tiers> = BTreeMap::new();
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(PipelineError::io(dir))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "parquet"))
        .collect();
    files.sort();
    for f in files {
        let b = parquet_io::read(&f)?;
        let s = |n: &str| {
            b.column_by_name(n)
                .and_then(|c| c.as_any().downcast_ref::<StringArray>().cloned())
        };
        let x = |n: &str| {
            b.column_by_name(n)
                .and_then(|c| c.as_any().downcast_ref::<Float64Array>().cloned())
        };
        let token = b.column_by_name("token").and_then(|c| {
            c.as_any()
                .downcast_ref::<arrow_array::Int32Array>()
                .cloned()
        });
        let (Some(rec), Some(sid), Some(tier), Some(label), Some(start), Some(end), Some(token)) = (
            s("recording_id"),
            s("sentence_id"),
            s("tier"),
            s("label"),
            x("start_s"),
            x("end_s"),
            token,
        ) else {
            return Err(PipelineError::Other(format!(
                "{}: not an alignments table",
                f.display()
            )));
        };
        let mut last_token: Option<(String, i32)> = None;
        for r in 0..b.num_rows() {
            let l = label.value(r);
            if gesture_align::is_silence_label(l) {
                last_token = None;
                continue;
            }
            let e = out.entry(rec.value(r).to_string()).or_default();
            let span = Span {
                label: l.to_string(),
                start: start.value(r),
                end: end.value(r),
            };
            if tier.value(r) == "phone" {
                e.1.push(span);
                continue;
            }
            let key = (!token.is_null(r)).then(|| (sid.value(r).to_string(), token.value(r)));
            match (e.0.last_mut(), &key) {
                (Some(prev), Some(k)) if last_token.as_ref() == Some(k) => {
                    prev.label.push(' ');
                    prev.label.push_str(l);
                    prev.end = span.end;
                }
                _ => e.0.push(span),
            }
            last_token = key;
        }
    }
    Ok(out)
}

/// What `align-eval` scores.
pub enum Hypothesis<'a> {
    /// An `alignments` table folder.
    Table(&'a Path),
    /// A folder of `<recording_id>.TextGrid` files (e.g. from `gesture align` or MFA).
    TextGrids(&'a Path),
}

/// Each TextGrid's word and phone spans, silences left out.
fn textgrid_spans(dir: &Path) -> Result<BTreeMap<String, Tiers>, PipelineError> {
    let mut out = BTreeMap::new();
    for entry in std::fs::read_dir(dir).map_err(PipelineError::io(dir))? {
        let path = entry.map_err(PipelineError::io(dir))?.path();
        let (Some(stem), Some("TextGrid")) = (
            path.file_stem().and_then(|s| s.to_str()),
            path.extension().and_then(|s| s.to_str()),
        ) else {
            continue;
        };
        let bytes = std::fs::read(&path).map_err(PipelineError::io(&path))?;
        let tg = textgrid::parse(&bytes).map_err(|e| input_error(&path, e))?;
        out.insert(
            stem.to_string(),
            (
                tier_spans(&tg, "words", false),
                tier_spans(&tg, "phones", true),
            ),
        );
    }
    Ok(out)
}

/// Boundary accuracy of `hypothesis` against `<reference>/<recording_id>.TextGrid`
/// files. Words are compared as transcript words: the reference's labels
/// normalised like the lexicon's, a table's words joined per transcript word
/// ("45" = forty five).
pub fn align_eval(hypothesis: Hypothesis<'_>, reference: &Path) -> Result<String, PipelineError> {
    let (hyp, source) = match hypothesis {
        Hypothesis::Table(dir) => (table_spans(dir)?, dir),
        Hypothesis::TextGrids(dir) => (textgrid_spans(dir)?, dir),
    };
    let alignments = source;
    let (mut words, mut phones) = (BoundaryErrors::default(), BoundaryErrors::default());
    let mut recordings = 0;
    let lexicon = Lexicon::new(None).map_err(|e| PipelineError::Other(e.to_string()))?;
    for (rec, (hw, hp)) in &hyp {
        let path = reference.join(format!("{rec}.TextGrid"));
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        let tg = textgrid::parse(&bytes).map_err(|e| input_error(&path, e))?;
        recordings += 1;
        // Only the reference items inside the aligned sentences count.
        let covered = |s: &Span, hyp: &[Span]| {
            hyp.iter()
                .any(|h| h.start - 0.5 <= s.start && s.end <= h.end + 0.5)
        };
        let rw: Vec<Span> = tier_spans(&tg, "words", false)
            .into_iter()
            .filter(|s| covered(s, hw))
            .map(|s| Span {
                label: normalise(&s.label, &|w| lexicon.contains(w)).join(" "),
                ..s
            })
            .collect();
        let rp: Vec<Span> = tier_spans(&tg, "phones", true)
            .into_iter()
            .filter(|s| covered(s, hp))
            .collect();
        words.extend(boundary_errors(&rw, hw));
        phones.extend(boundary_errors(&rp, hp));
    }
    if recordings == 0 {
        return Err(PipelineError::Other(format!(
            "no recording of {} has a reference TextGrid in {}",
            alignments.display(),
            reference.display()
        )));
    }
    let mut out = format!(
        "alignment accuracy over {recordings} recordings (reference: {})\n",
        reference.display()
    );
    for (name, e, tols) in [
        ("phone boundaries", &phones, [0.010, 0.020, 0.025, 0.050]),
        ("word boundaries", &words, [0.010, 0.025, 0.050, 0.100]),
    ] {
        let _ = write!(
            out,
            "{name:<17} {:>6} compared, {:>4} reference items unmatched; mean abs error {:>5.1} ms;",
            e.errors.len(),
            e.unmatched,
            e.mean_abs() * 1000.0
        );
        for t in tols {
            let _ = write!(
                out,
                " {:>5.1}% <= {:.0} ms",
                100.0 * e.within(t),
                t * 1000.0
            );
        }
        out.push('\n');
    }
    Ok(out)
}
