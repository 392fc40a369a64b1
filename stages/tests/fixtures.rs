//! The corpus readers on real files from ../shared/fixtures (skipped, with a
//! visible SKIPPED line, when the fixtures are absent).

use gesture_stages::transcript::{self, TranscriptFormat};
use gesture_stages::{bvh, textgrid, wav};
use gesture_test_support::fixture;

fn read(test: &str, rel: &str) -> Option<Vec<u8>> {
    fixture(test, rel).map(|p| std::fs::read(p).unwrap())
}

#[test]
fn real_bvh_files_parse_with_their_frame_counts_and_rates() {
    let t = "real_bvh_files_parse_with_their_frame_counts_and_rates";
    for (rel, frames, fps, root_channels) in [
        ("zeggs-067/067_Speech_2_x_1_0.bvh", 2065, 30.0, 6),
        (
            "trinity-gesticulator/gesticulator_jeremy_howard_20fps.bvh",
            520,
            20.0,
            6,
        ),
        ("cmu-assimp/01_01.bvh", 2752, 120.0, 6),
        ("geno-zeggs-skeleton/Geno_bind.bvh", 2, 60.0, 6),
    ] {
        let Some(bytes) = read(t, rel) else { continue };
        let b =
            bvh::parse(&String::from_utf8_lossy(&bytes)).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!(b.num_frames(), frames, "{rel}");
        assert!((b.fps() - fps).abs() < 0.01, "{rel}: {}", b.fps());
        assert_eq!(b.joints[0].channels.len(), root_channels, "{rel}");
        assert_eq!(b.motion.len(), frames * b.channels_per_frame(), "{rel}");
    }
    // The Trinity skeleton carries the paper's 15 upper-body joints.
    if let Some(bytes) = read(
        t,
        "trinity-gesticulator/gesticulator_jeremy_howard_20fps.bvh",
    ) {
        let b = bvh::parse(&String::from_utf8_lossy(&bytes)).unwrap();
        for j in [
            "Spine",
            "Spine1",
            "Spine2",
            "Spine3",
            "Neck",
            "Neck1",
            "Head",
            "RightShoulder",
            "RightArm",
            "RightForeArm",
            "RightHand",
            "LeftShoulder",
            "LeftArm",
            "LeftForeArm",
            "LeftHand",
        ] {
            assert!(b.joint_index(j).is_some(), "{j}");
        }
    }
    // Six channels on every joint.
    if let Some(bytes) = read(t, "geno-zeggs-skeleton/Geno_stance.bvh") {
        let b = bvh::parse(&String::from_utf8_lossy(&bytes)).unwrap();
        assert!(b.joints.iter().all(|j| j.channels.len() == 6));
    }
}

#[test]
fn truncating_a_real_bvh_anywhere_gives_a_line_numbered_error() {
    let t = "truncating_a_real_bvh_anywhere_gives_a_line_numbered_error";
    let Some(bytes) = read(t, "zeggs-067/067_Speech_2_x_1_0.bvh") else {
        return;
    };
    let text = String::from_utf8_lossy(&bytes);
    for frac in [0.01, 0.1, 0.5, 0.9, 0.999] {
        let cut = (text.len() as f64 * frac) as usize;
        let e = bvh::parse(&text[..cut]).unwrap_err();
        assert!(
            e.location
                .as_deref()
                .is_some_and(|l| l.starts_with("line ")),
            "{frac}: {e}"
        );
    }
}

#[test]
fn real_wavs_report_rate_channels_and_duration() {
    let t = "real_wavs_report_rate_channels_and_duration";
    for (rel, rate, channels, seconds) in [
        ("trinity-audio/audio3_20sec.wav", 44100, 2, 20.0),
        ("zeggs-067/067_Speech_2_x_1_0.wav", 16000, 1, 68.83),
        (
            "librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb-0870.wav",
            16000,
            1,
            7.1,
        ),
        ("dsg-tts/tts.wav", 24000, 1, 9.26),
    ] {
        let Some(bytes) = read(t, rel) else { continue };
        let info = wav::probe(&bytes).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert_eq!((info.sample_rate, info.channels), (rate, channels), "{rel}");
        assert!(
            (info.duration_s() - seconds).abs() < 0.05,
            "{rel}: {}",
            info.duration_s()
        );
        // A cut-off copy is caught.
        let e = wav::probe(&bytes[..bytes.len() / 2])
            .unwrap_err()
            .to_string();
        assert!(e.contains("truncated"), "{rel}: {e}");
    }
}

#[test]
fn real_transcripts_in_every_form() {
    let t = "real_transcripts_in_every_form";
    if let Some(bytes) = read(t, "trinity-gesticulator/jeremy_howard.json") {
        let tr = transcript::parse("jeremy_howard.json", &bytes).unwrap();
        assert_eq!(tr.format, TranscriptFormat::GoogleStt);
        assert_eq!(tr.segments.len(), 2);
        let first = &tr.segments[0].words[0];
        assert_eq!(
            (first.word.as_str(), first.start_s, first.end_s),
            ("deep", Some(0.4), Some(0.8))
        );
    }
    for n in ["0870", "0880", "0890", "0920", "0930"] {
        let rel = format!("librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb-{n}.json");
        let Some(bytes) = read(t, &rel) else { continue };
        let tr = transcript::parse(&rel, &bytes).unwrap();
        assert_eq!(tr.format, TranscriptFormat::Pocketsphinx);
        let txt = read(t, &rel.replace(".json", ".txt")).unwrap();
        let want: Vec<String> = String::from_utf8_lossy(&txt)
            .split_whitespace()
            .map(str::to_string)
            .collect();
        let got: Vec<String> = tr.words().map(|w| w.word.clone()).collect();
        assert_eq!(got, want, "{rel}");
    }
    if let Some(bytes) = read(t, "dsg-tts/tts_align.txt") {
        // Gentle JSON under a .txt name: parse it as the JSON it holds.
        let tr = transcript::parse("tts_align.json", &bytes).unwrap();
        assert_eq!(tr.format, TranscriptFormat::Gentle);
        assert_eq!(tr.words().next().unwrap().word, "Nice");
        assert!(tr.words().any(|w| w.word.ends_with(',')));
    }
    if let Some(bytes) = read(t, "dsg-tts/tts_align_process.tsv") {
        let tr = transcript::parse("tts_align_process.tsv", &bytes).unwrap();
        let w: Vec<_> = tr.words().collect();
        assert_eq!(
            (w[0].word.as_str(), w[0].start_s, w[0].end_s),
            ("Nice", Some(0.13), Some(0.43))
        );
    }
    if let Some(bytes) = read(t, "praatio/mary.TextGrid") {
        let tr = transcript::parse("mary.TextGrid", &bytes).unwrap();
        assert!(tr.words().count() > 0);
        assert!(
            tr.words()
                .all(|w| w.start_s.is_some() && w.end_s >= w.start_s)
        );
    }
}

#[test]
fn real_textgrids_long_and_short_forms() {
    let t = "real_textgrids_long_and_short_forms";
    for rel in [
        "praatio/mary.TextGrid",
        "praatio/bobby_words.TextGrid",
        "praatio/bobby_phones.TextGrid",
    ] {
        let Some(bytes) = read(t, rel) else { continue };
        let tg = textgrid::parse(&bytes).unwrap_or_else(|e| panic!("{rel}: {e}"));
        assert!(!tg.tiers.is_empty(), "{rel}");
        for tier in &tg.tiers {
            for w in tier.items.windows(2) {
                assert!(
                    w[0].xmax <= w[1].xmin + 1e-9,
                    "{rel}: {} overlaps",
                    tier.name
                );
            }
        }
    }
}
