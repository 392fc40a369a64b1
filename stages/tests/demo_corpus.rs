//! Checks of the committed demo corpus (data/demo): transcripts against the
//! exact Festival alignments, and its size.

use std::path::{Path, PathBuf};

use gesture_formats::textgrid::{self, is_silence};
use gesture_formats::{transcript, wav};

fn demo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/demo")
}

fn ids() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(demo().join("Audio"))
        .unwrap()
        .flatten()
        .map(|e| {
            e.file_name()
                .to_string_lossy()
                .trim_end_matches(".wav")
                .to_string()
        })
        .collect();
    v.sort();
    v
}

fn bare(w: &str) -> String {
    w.trim_matches(|c: char| !c.is_alphanumeric())
        .to_lowercase()
}

#[test]
fn has_six_to_eight_recordings_of_40_to_60_s_and_at_least_80_sentences() {
    let ids = ids();
    assert!((6..=8).contains(&ids.len()), "{ids:?}");
    let mut total = 0.0;
    let mut sentences = 0;
    for id in &ids {
        let info =
            wav::probe(&std::fs::read(demo().join(format!("Audio/{id}.wav"))).unwrap()).unwrap();
        assert_eq!(
            (info.sample_rate, info.channels, info.bits_per_sample),
            (16000, 1, 16),
            "{id}"
        );
        assert!(
            (40.0..=60.0).contains(&info.duration_s()),
            "{id}: {} s",
            info.duration_s()
        );
        total += info.duration_s();
        let t = transcript::parse(
            "x.json",
            &std::fs::read(demo().join(format!("Transcripts/{id}.json"))).unwrap(),
        )
        .unwrap();
        sentences += t
            .words()
            .filter(|w| w.word.ends_with(['.', '?', '!']))
            .count();
        assert!(t.segments.len() >= 2, "{id}: several segments expected");
    }
    assert!(sentences >= 80, "{sentences} sentences");
    assert!((300.0..=450.0).contains(&total), "{total} s in all");
}

#[test]
fn transcript_words_match_the_textgrid_within_50_ms_and_phones_cover_every_word() {
    for id in ids() {
        let t = transcript::parse(
            "x.json",
            &std::fs::read(demo().join(format!("Transcripts/{id}.json"))).unwrap(),
        )
        .unwrap();
        let tg = textgrid::parse(
            &std::fs::read(demo().join(format!("Alignments/{id}.TextGrid"))).unwrap(),
        )
        .unwrap();
        let words: Vec<_> = tg
            .tier("words")
            .unwrap()
            .items
            .iter()
            .filter(|i| !is_silence(&i.text))
            .collect();
        let phones = &tg.tier("phones").unwrap().items;
        let got: Vec<_> = t.words().collect();
        assert_eq!(got.len(), words.len(), "{id}");
        for (w, g) in got.iter().zip(&words) {
            assert_eq!(bare(&w.word), bare(&g.text), "{id}");
            assert!(
                (w.start_s.unwrap() - g.xmin).abs() <= 0.05 + 1e-9,
                "{id} {}: {} vs {}",
                w.word,
                w.start_s.unwrap(),
                g.xmin
            );
            assert!(
                (w.end_s.unwrap() - g.xmax).abs() <= 0.05 + 1e-9,
                "{id} {}",
                w.word
            );
            // The word's span is tiled by non-silent phones whose bounds are its bounds.
            let inside: Vec<_> = phones
                .iter()
                .filter(|p| p.xmin >= g.xmin - 1e-6 && p.xmax <= g.xmax + 1e-6)
                .collect();
            assert!(!inside.is_empty(), "{id} {}: no phones", g.text);
            assert!(
                (inside[0].xmin - g.xmin).abs() < 1e-6
                    && (inside.last().unwrap().xmax - g.xmax).abs() < 1e-6,
                "{id} {}",
                g.text
            );
            assert!(inside.iter().any(|p| p.text != "sil"), "{id} {}", g.text);
        }
        // Phones tile the whole recording, with ARPAbet labels.
        assert_eq!(phones[0].xmin, 0.0);
        for p in phones.windows(2) {
            assert!(
                (p[0].xmax - p[1].xmin).abs() < 1e-9,
                "{id}: gap at {}",
                p[0].xmax
            );
        }
        for p in phones {
            let base = p.text.trim_end_matches(['0', '1', '2']);
            assert!(
                p.text == "sil"
                    || (base.len() <= 2 && base.chars().all(|c| c.is_ascii_uppercase())),
                "{id}: {}",
                p.text
            );
        }
    }
}

#[test]
fn the_committed_demo_corpus_is_at_most_15_mb() {
    // Motion/ is generated at build time (gesture demo-motion) and not committed.
    let mut bytes = 0;
    for sub in ["Audio", "Transcripts", "Alignments"] {
        let path = demo().join(sub);
        let dir = std::fs::read_dir(&path)
            .unwrap_or_else(|e| panic!("{}: {e} (a committed folder)", path.display()));
        for e in dir.flatten() {
            bytes += e.metadata().unwrap().len();
        }
    }
    assert!(bytes <= 15 * 1024 * 1024, "{bytes} bytes");
}
