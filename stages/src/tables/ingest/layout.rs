//! Which files of a corpus folder belong to which recording.
//!
//! Four layouts are recognised, from a listing of the folder's files
//! (relative paths with `/` separators), tried in the order of
//! [`discover`]: the release root, GENEA, BEAT2, generic:
//!
//! - **BEAT2** (BEAT-X, as PantoMatrix's loaders read it):
//!   `wave16k/NAME.wav`, `smplxflame_30/NAME.npz` (SMPL-X),
//!   `textgrid/NAME.TextGrid`, and the split in `train_test_split.csv`
//!   (columns `id`, `type`; [`super::split::parse_split_csv`]).
//! - **GENEA 2020 release root**: `Training_data/` and/or `Test_data/`, each in
//!   the GENEA layout below; `subset` is the folder name.
//! - **GENEA 2020 / Trinity**: `Audio/NAME.wav`, `Motion/NAME.{bvh,npz}`,
//!   `Transcripts/NAME.{json,tsv,TextGrid,txt}`.
//! - **generic**: `NAME.wav` with optional motion `NAME.bvh` or `NAME.npz`
//!   (SMPL-X / SMPL-H) and a transcript `NAME.{json,tsv,TextGrid,txt}` side
//!   by side at the top level.
//!
//! Audio is what makes a recording; motion and transcript are optional. A
//! motion or transcript file without audio is reported, not dropped
//! silently. When a recording has several transcripts the first of
//! json, tsv, TextGrid, txt is used; of two motion files the BVH, the other
//! reported. Extensions match in any case.

use std::collections::BTreeMap;

use gesture_core::error::InputError;
use gesture_formats::transcript::TRANSCRIPT_EXTENSIONS;

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Layout {
    Beat2,
    GeneaRelease,
    Genea,
    Generic,
}

impl Layout {
    pub fn as_str(self) -> &'static str {
        match self {
            Layout::Beat2 => "BEAT2 (wave16k/, smplxflame_30/, textgrid/, train_test_split.csv)",
            Layout::GeneaRelease => "GENEA 2020 release (Training_data/, Test_data/)",
            Layout::Genea => "GENEA 2020 (Audio/, Motion/, Transcripts/)",
            Layout::Generic => "generic (NAME.wav + NAME.bvh or NAME.npz + transcript)",
        }
    }
}

/// The files of one recording, as paths relative to the corpus folder.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct RecordingFiles {
    pub id: String,
    pub subset: Option<String>,
    pub audio: String,
    pub motion: Option<String>,
    pub transcript: Option<String>,
}

#[derive(Debug, Clone, PartialEq)]
pub struct Discovery {
    pub layout: Layout,
    /// Sorted by id.
    pub recordings: Vec<RecordingFiles>,
    /// Files that belong to no recording, by the id they would have had.
    pub orphans: Vec<(String, InputError)>,
    /// The layout's split file (BEAT2's `train_test_split.csv`), if present.
    pub split_file: Option<String>,
}

const SUBSETS: &[&str] = &["Training_data", "Test_data"];
/// Motion file extensions, the preferred first.
const MOTION_EXTENSIONS: &[&str] = &["bvh", "npz"];
/// BEAT2's folders and split file.
const BEAT2_AUDIO: &str = "wave16k";
const BEAT2_MOTION: &str = "smplxflame_30";
const BEAT2_TRANSCRIPTS: &str = "textgrid";
pub const BEAT2_SPLIT: &str = "train_test_split.csv";

/// The release subset a recording's file lies in (`Test_data/Audio/x.wav`
/// -> `Test_data`), as [`discover`] assigns it: only the release layout has
/// files under a subset folder.
pub fn subset_of(path: &str) -> Option<&'static str> {
    let first = first_component(path);
    if first == path {
        return None;
    }
    SUBSETS
        .iter()
        .copied()
        .find(|s| first.eq_ignore_ascii_case(s))
}

/// Group a folder listing into recordings.
pub fn discover(files: &[String]) -> Discovery {
    let in_dir = |dir: &str| {
        files
            .iter()
            .any(|f| first_component(f).eq_ignore_ascii_case(dir))
    };
    let mut d = Discovery {
        layout: Layout::Generic,
        recordings: Vec::new(),
        orphans: Vec::new(),
        split_file: None,
    };
    if SUBSETS.iter().any(|s| in_dir(s)) {
        d.layout = Layout::GeneaRelease;
        for subset in SUBSETS {
            let Some(prefix) = files
                .iter()
                .map(|f| first_component(f))
                .find(|c| c.eq_ignore_ascii_case(subset))
            else {
                continue;
            };
            let inner: Vec<String> = files
                .iter()
                .filter_map(|f| f.strip_prefix(prefix)?.strip_prefix('/'))
                .map(str::to_string)
                .collect();
            let part = genea(&inner, &format!("{prefix}/"), Some(subset));
            merge(&mut d, part);
        }
    } else if in_dir("Audio") {
        d.layout = Layout::Genea;
        let part = genea(files, "", None);
        merge(&mut d, part);
    } else if in_dir(BEAT2_AUDIO) || in_dir(BEAT2_MOTION) {
        d.layout = Layout::Beat2;
        d.split_file = files
            .iter()
            .find(|f| f.eq_ignore_ascii_case(BEAT2_SPLIT))
            .cloned();
        let part = group(
            under(files, BEAT2_AUDIO, &["wav"]),
            under(files, BEAT2_MOTION, &["npz"]),
            under(files, BEAT2_TRANSCRIPTS, TRANSCRIPT_EXTENSIONS),
            "",
            None,
            true,
        );
        merge(&mut d, part);
    } else {
        let top: Vec<&str> = files
            .iter()
            .map(String::as_str)
            .filter(|f| !f.contains('/'))
            .collect();
        let part = group(
            top.iter().copied().filter(|f| has_ext(f, &["wav"])),
            top.iter()
                .copied()
                .filter(|f| has_ext(f, MOTION_EXTENSIONS)),
            top.iter()
                .copied()
                .filter(|f| has_ext(f, TRANSCRIPT_EXTENSIONS)),
            "",
            None,
            false,
        );
        merge(&mut d, part);
    }
    d.recordings.sort_by(|a, b| a.id.cmp(&b.id));
    d
}

fn merge(d: &mut Discovery, part: (Vec<RecordingFiles>, Vec<(String, InputError)>)) {
    for r in part.0 {
        if let Some(first) = d.recordings.iter().find(|x| x.id == r.id) {
            let msg = format!(
                "recording id '{}' appears twice ({} and {}); only the first is used",
                r.id, first.audio, r.audio
            );
            d.orphans
                .push((r.id.clone(), InputError::new(msg).in_file(&r.audio)));
        } else {
            d.recordings.push(r);
        }
    }
    d.orphans.extend(part.1);
}

/// The files directly in folder `dir` (any case) with one of `exts`.
fn under<'a>(
    files: &'a [String],
    dir: &'a str,
    exts: &'a [&'a str],
) -> impl Iterator<Item = &'a str> {
    files.iter().filter_map(move |f| {
        let (d, name) = f.split_once('/')?;
        (d.eq_ignore_ascii_case(dir) && !name.contains('/') && has_ext(name, exts))
            .then_some(f.as_str())
    })
}

fn genea(
    files: &[String],
    prefix: &str,
    subset: Option<&str>,
) -> (Vec<RecordingFiles>, Vec<(String, InputError)>) {
    group(
        under(files, "Audio", &["wav"]),
        under(files, "Motion", MOTION_EXTENSIONS),
        under(files, "Transcripts", TRANSCRIPT_EXTENSIONS),
        prefix,
        subset,
        true,
    )
}

fn group<'a>(
    audio: impl Iterator<Item = &'a str>,
    motion: impl Iterator<Item = &'a str>,
    transcripts: impl Iterator<Item = &'a str>,
    prefix: &str,
    subset: Option<&str>,
    report_stray_txt: bool,
) -> (Vec<RecordingFiles>, Vec<(String, InputError)>) {
    let mut recs: BTreeMap<String, RecordingFiles> = BTreeMap::new();
    let mut orphans = Vec::new();
    for a in audio {
        let id = stem(a).to_string();
        recs.entry(id.clone()).or_insert_with(|| RecordingFiles {
            id,
            subset: subset.map(str::to_string),
            audio: format!("{prefix}{a}"),
            motion: None,
            transcript: None,
        });
    }
    let mut ms: Vec<&str> = motion.collect();
    ms.sort_by_key(|m| MOTION_EXTENSIONS.iter().position(|e| has_ext(m, &[e])));
    for m in ms {
        let path = format!("{prefix}{m}");
        match recs.get_mut(stem(m)) {
            Some(r) if r.motion.is_none() => r.motion = Some(path),
            Some(r) => orphans.push((
                r.id.clone(),
                InputError::new(format!(
                    "a second motion file for '{}'; {} is used",
                    r.id,
                    r.motion.as_deref().unwrap_or_default()
                ))
                .in_file(&path),
            )),
            None => orphans.push(orphan(stem(m), &path, "motion")),
        }
    }
    let mut ts: Vec<&str> = transcripts.collect();
    // Preferred form first, so the first one seen for a recording wins.
    ts.sort_by_key(|t| TRANSCRIPT_EXTENSIONS.iter().position(|e| has_ext(t, &[e])));
    for t in ts {
        match recs.get_mut(stem(t)) {
            Some(r) if r.transcript.is_none() => r.transcript = Some(format!("{prefix}{t}")),
            Some(_) => {}
            // A stray .txt beside audio files is as likely a README as a transcript.
            None if !report_stray_txt && has_ext(t, &["txt"]) => {}
            None => orphans.push(orphan(stem(t), &format!("{prefix}{t}"), "transcript")),
        }
    }
    (recs.into_values().collect(), orphans)
}

fn orphan(id: &str, path: &str, what: &str) -> (String, InputError) {
    (
        id.to_string(),
        InputError::new(format!(
            "{what} file has no audio file '{id}.wav' beside it; ignored"
        ))
        .in_file(path),
    )
}

fn first_component(path: &str) -> &str {
    path.split('/').next().unwrap_or(path)
}

fn file_name(path: &str) -> &str {
    path.rsplit('/').next().unwrap_or(path)
}

fn stem(path: &str) -> &str {
    let name = file_name(path);
    name.rsplit_once('.').map(|(s, _)| s).unwrap_or(name)
}

fn has_ext(path: &str, exts: &[&str]) -> bool {
    file_name(path)
        .rsplit_once('.')
        .is_some_and(|(s, e)| !s.is_empty() && exts.iter().any(|x| e.eq_ignore_ascii_case(x)))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn list(paths: &[&str]) -> Vec<String> {
        paths.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn genea_layout_groups_by_stem() {
        let d = discover(&list(&[
            "Audio/Recording_001.wav",
            "Audio/Recording_002.WAV",
            "Motion/Recording_001.bvh",
            "Motion/Recording_009.bvh",
            "Transcripts/Recording_001.txt",
            "Transcripts/Recording_001.json",
            "README.md",
        ]));
        assert_eq!(d.layout, Layout::Genea);
        assert_eq!(d.recordings.len(), 2);
        let r = &d.recordings[0];
        assert_eq!(r.motion.as_deref(), Some("Motion/Recording_001.bvh"));
        assert_eq!(
            r.transcript.as_deref(),
            Some("Transcripts/Recording_001.json")
        );
        assert_eq!(d.recordings[1].motion, None);
        assert_eq!(d.orphans.len(), 1);
        assert!(
            d.orphans[0]
                .1
                .to_string()
                .contains("Motion/Recording_009.bvh")
        );
    }

    #[test]
    fn release_root_has_subsets() {
        let d = discover(&list(&[
            "Training_data/Audio/Recording_001.wav",
            "Training_data/Transcripts/Recording_001.json",
            "Test_data/Audio/TestSeq001.wav",
        ]));
        assert_eq!(d.layout, Layout::GeneaRelease);
        assert_eq!(d.recordings.len(), 2);
        assert_eq!(d.recordings[0].id, "Recording_001");
        assert_eq!(
            d.recordings[0].transcript.as_deref(),
            Some("Training_data/Transcripts/Recording_001.json")
        );
        assert_eq!(d.recordings[1].subset.as_deref(), Some("Test_data"));
        for r in &d.recordings {
            assert_eq!(subset_of(&r.audio), r.subset.as_deref(), "{}", r.audio);
        }
    }

    #[test]
    fn beat2_layout_has_its_folders_and_split_file() {
        let d = discover(&list(&[
            "wave16k/2_scott_0_1_1.wav",
            "wave16k/2_scott_0_2_2.wav",
            "smplxflame_30/2_scott_0_1_1.npz",
            "smplxflame_30/2_scott_0_9_9.npz",
            "textgrid/2_scott_0_1_1.TextGrid",
            "train_test_split.csv",
            "weights/vq.bin",
        ]));
        assert_eq!(d.layout, Layout::Beat2);
        assert_eq!(d.split_file.as_deref(), Some("train_test_split.csv"));
        assert_eq!(d.recordings.len(), 2);
        let r = &d.recordings[0];
        assert_eq!(r.motion.as_deref(), Some("smplxflame_30/2_scott_0_1_1.npz"));
        assert_eq!(
            r.transcript.as_deref(),
            Some("textgrid/2_scott_0_1_1.TextGrid")
        );
        assert_eq!(d.recordings[1].motion, None);
        assert_eq!(d.orphans.len(), 1, "{:?}", d.orphans);
        assert!(d.orphans[0].1.to_string().contains("2_scott_0_9_9.npz"));
    }

    #[test]
    fn npz_motion_sits_beside_the_audio_and_a_bvh_wins() {
        let d = discover(&list(&["a.wav", "a.npz", "b.wav", "b.npz", "b.bvh"]));
        assert_eq!(d.layout, Layout::Generic);
        assert_eq!(d.recordings[0].motion.as_deref(), Some("a.npz"));
        assert_eq!(d.recordings[1].motion.as_deref(), Some("b.bvh"));
        assert_eq!(d.orphans.len(), 1);
        let e = d.orphans[0].1.to_string();
        assert!(e.contains("b.npz") && e.contains("b.bvh is used"), "{e}");
    }

    #[test]
    fn generic_layout_reads_the_top_level() {
        let d = discover(&list(&[
            "a.wav",
            "a.bvh",
            "a.tsv",
            "a.txt",
            "b.wav",
            "sub/c.wav",
            "c.json",
        ]));
        assert_eq!(d.layout, Layout::Generic);
        assert_eq!(d.recordings.len(), 2);
        assert_eq!(d.recordings[0].transcript.as_deref(), Some("a.tsv"));
        assert_eq!(d.orphans.len(), 1);
    }
}
