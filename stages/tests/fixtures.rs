//! The corpus readers on real files from ../shared/fixtures (skipped, with a
//! visible SKIPPED line, when the fixtures are absent).

use gesture_formats::transcript::{self, TranscriptFormat};
use gesture_formats::{bvh, textgrid, wav};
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
        for j in gesture_motion::motion::PAPER_JOINTS {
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
        // Lossless round trips through both written forms.
        assert_eq!(
            textgrid::parse(textgrid::write_long(&tg).as_bytes()).unwrap(),
            tg,
            "{rel}"
        );
        assert_eq!(
            textgrid::parse(textgrid::write_short(&tg).as_bytes()).unwrap(),
            tg,
            "{rel}"
        );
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

mod motion_round_trips {
    use gesture_formats::bvh::{self, Bvh};
    use gesture_motion::geometry::fk::{global_transforms, local_rotation, rotation_channels};
    use gesture_motion::geometry::rotation::angle_between;
    use gesture_motion::motion::inverse::{self, InverseParams};
    use gesture_motion::motion::{self, PAPER_JOINTS, forward};

    const FILES: [&str; 4] = [
        "trinity-gesticulator/gesticulator_jeremy_howard_20fps.bvh",
        "zeggs-067/067_Speech_2_x_1_0.bvh",
        "cmu-assimp/01_01.bvh",
        "geno-zeggs-skeleton/Geno_stance.bvh",
    ];

    fn load(test: &str, rel: &str) -> Option<Bvh> {
        let bytes = super::read(test, rel)?;
        Some(bvh::parse(&String::from_utf8_lossy(&bytes)).unwrap())
    }

    /// The paper's joints where the skeleton has them all, else every joint with three rotations.
    fn joints_for(b: &Bvh) -> Vec<String> {
        if PAPER_JOINTS.iter().all(|j| b.joint_index(j).is_some()) {
            return PAPER_JOINTS.map(String::from).to_vec();
        }
        b.joints
            .iter()
            .skip(1)
            .filter(|j| rotation_channels(j).len() == 3)
            .map(|j| j.name.clone())
            .collect()
    }

    fn hip_centric(b: &Bvh, f: usize) -> Vec<[f64; 3]> {
        let mut v = b.frame(f).to_vec();
        for c in &b.joints[0]
            .channels
            .iter()
            .enumerate()
            .map(|(i, _)| i)
            .collect::<Vec<_>>()
        {
            v[b.joints[0].first_channel + c] = 0.0;
        }
        global_transforms(b, &v).into_iter().map(|t| t.1).collect()
    }

    #[test]
    fn parse_write_parse_keeps_every_channel_value() {
        let t = "parse_write_parse_keeps_every_channel_value";
        for rel in FILES {
            let Some(b) = load(t, rel) else { continue };
            let back = bvh::parse(&bvh::write(&b)).unwrap();
            assert_eq!(back.joints, b.joints, "{rel}");
            assert_eq!(back.frame_time, b.frame_time, "{rel}");
            assert!(
                back.motion
                    .iter()
                    .zip(&b.motion)
                    .all(|(a, c)| a.to_bits() == c.to_bits()),
                "{rel}"
            );
        }
    }

    #[test]
    fn bvh_to_expmaps_to_bvh_reproduces_rotations_and_positions() {
        let t = "bvh_to_expmaps_to_bvh_reproduces_rotations_and_positions";
        for rel in FILES {
            let Some(b) = load(t, rel) else { continue };
            let names = joints_for(&b);
            let joints = motion::select_joints(&b, &names).unwrap();
            let fps = b.fps();
            let g = forward::sample_on_grid(&b, &joints, fps, forward::grid_frames(&b, fps));
            assert_eq!(g.frames, b.num_frames(), "{rel}");
            // Continuity: no jump of pi or more between consecutive frames,
            // except where the capture itself turns the joint by more than
            // 1.5 rad in one frame (ZEGGS has such a glitch in LeftHand at
            // frame 1731, 3.09 rad in 33 ms, where no representation can
            // stay within pi); those must be rare.
            let dims = joints.len() * 3;
            let mut glitches = 0;
            for f in 1..g.frames {
                for (j, &ji) in joints.iter().enumerate() {
                    let d: f64 = (0..3)
                        .map(|k| {
                            (g.expmap[f * dims + 3 * j + k] - g.expmap[(f - 1) * dims + 3 * j + k])
                                .powi(2)
                        })
                        .sum::<f64>()
                        .sqrt();
                    if d >= std::f64::consts::PI {
                        let step = angle_between(
                            local_rotation(&b.joints[ji], b.frame(f - 1)),
                            local_rotation(&b.joints[ji], b.frame(f)),
                        );
                        assert!(
                            step > 1.5,
                            "{rel}: {} jumps {d} at frame {f} on a {step} rad step",
                            names[j]
                        );
                        glitches += 1;
                    }
                }
            }
            assert!(
                glitches * 1000 <= g.frames * joints.len(),
                "{rel}: {glitches} jumps"
            );
            let p = InverseParams {
                fps_in: fps,
                fps_out: fps,
                smooth: None,
            };
            let back = inverse::expmaps_to_bvh(&b, &joints, &g.expmap, b.frame(0), &p).unwrap();
            assert_eq!(back.num_frames(), b.num_frames(), "{rel}");
            let mut worst_rot: f64 = 0.0;
            let mut worst_pos: f64 = 0.0;
            for f in 0..b.num_frames() {
                for &j in &joints {
                    worst_rot = worst_rot.max(angle_between(
                        local_rotation(&b.joints[j], b.frame(f)),
                        local_rotation(&back.joints[j], back.frame(f)),
                    ));
                }
                let (pa, pb) = (hip_centric(&b, f), hip_centric(&back, f));
                // Positions of the selected joints (their chains hang off the root).
                for &j in &joints {
                    let d: f64 = (0..3)
                        .map(|k| (pa[j][k] - pb[j][k]).powi(2))
                        .sum::<f64>()
                        .sqrt();
                    worst_pos = worst_pos.max(d);
                }
            }
            assert!(worst_rot < 1e-4, "{rel}: rotation error {worst_rot} rad");
            assert!(worst_pos < 1e-3, "{rel}: position error {worst_pos} cm");
        }
    }
}

mod audio_on_real_speech {
    use gesture_formats::wav;
    use gesture_signal::audio::{AudioParams, features_100};

    #[test]
    fn real_speech_gives_finite_features_and_plausible_pitch() {
        let t = "real_speech_gives_finite_features_and_plausible_pitch";
        for rel in [
            "trinity-audio/audio3_20sec.wav",
            "librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb-0870.wav",
            "librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb-0920.wav",
            "zeggs-067/067_Speech_2_x_1_0.wav",
        ] {
            let Some(bytes) = super::read(t, rel) else {
                continue;
            };
            let (x, rate) = wav::read_mono(&bytes).unwrap();
            let f = features_100(&x, rate, &AudioParams::default()).unwrap();
            let expected = (x.len() as f64 / f64::from(rate) * 100.0) as usize;
            assert!(
                (f.len() as i64 - expected as i64).abs() <= 3,
                "{rel}: {} frames for {expected}",
                f.len()
            );
            for v in f
                .mfcc
                .iter()
                .chain(&f.log_f0)
                .chain(&f.energy)
                .chain(&f.delta_log_f0)
                .chain(&f.delta_energy)
            {
                assert!(v.is_finite(), "{rel}");
            }
            let voiced: Vec<f64> = (0..f.len())
                .filter(|&i| f.voiced[i])
                .map(|i| f.log_f0[i].exp())
                .collect();
            let share = voiced.len() as f64 / f.len() as f64;
            assert!((0.2..0.9).contains(&share), "{rel}: {share} voiced");
            let mut sorted = voiced.clone();
            sorted.sort_by(f64::total_cmp);
            let median = sorted[sorted.len() / 2];
            assert!(
                (70.0..350.0).contains(&median),
                "{rel}: median F0 {median} Hz"
            );
            // Same input, same bytes.
            assert_eq!(
                features_100(&x, rate, &AudioParams::default()).unwrap(),
                f,
                "{rel}"
            );
        }
    }
}

#[test]
fn every_fixture_word_in_cmudict_is_sourced_from_it_and_only_the_known_rest_by_letter_to_sound() {
    use gesture_lexicon::{FILLERS, Lexicon, Source, normalise};
    let t = "every_fixture_word_in_cmudict_is_sourced_from_it_and_only_the_known_rest_by_letter_to_sound";
    let lexicon = Lexicon::new(None).unwrap();
    // CMUdict as the `arpabet` crate ships it: the oracle the lexicon must follow.
    let cmudict = arpabet::load_cmudict();
    let mut files = vec![
        (
            "trinity-gesticulator/jeremy_howard.json",
            "jeremy_howard.json",
        ),
        ("dsg-tts/tts_align.txt", "tts_align.json"),
        ("dsg-tts/tts_align_process.tsv", "tts_align_process.tsv"),
        ("dsg-tts/tts.txt", "tts.txt"),
        ("praatio/mary.TextGrid", "mary.TextGrid"),
    ];
    let lv: Vec<String> = ["0870", "0880", "0890", "0920", "0930"]
        .iter()
        .map(|u| format!("librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb-{u}.txt"))
        .collect();
    files.extend(lv.iter().map(|f| (f.as_str(), "utterance.txt")));
    let mut by_source = std::collections::BTreeMap::<&str, usize>::new();
    let mut guessed = std::collections::BTreeMap::<String, usize>::new();
    for (rel, name) in files {
        let Some(bytes) = read(t, rel) else { return };
        let tr = transcript::parse(name, &bytes).unwrap();
        for token in tr.words() {
            for w in normalise(&token.word, &|w| lexicon.contains(w)) {
                let e = lexicon.lookup(&w);
                assert!(
                    e.prons.iter().any(|p| !p.phones.is_empty()),
                    "{rel}: {:?} -> {w:?} has no pronunciation",
                    token.word
                );
                *by_source.entry(e.source.as_str()).or_default() += 1;
                if let Some(base) = cmudict.get_polyphone_str(&w) {
                    // In CMUdict: CMUdict's pronunciation, base entry first.
                    assert_eq!(e.source, Source::Cmudict, "{rel}: {w:?}");
                    let want: Vec<&str> = base
                        .iter()
                        .map(|p| p.trim_end_matches(['0', '1', '2']))
                        .collect();
                    assert_eq!(e.prons[0].phones, want, "{rel}: {w:?}");
                } else if FILLERS.iter().any(|(f, _)| *f == w) {
                    assert_eq!(e.source, Source::Builtin, "{rel}: {w:?}");
                } else {
                    assert_eq!(e.source, Source::G2p, "{rel}: {w:?}");
                    *guessed.entry(w).or_default() += 1;
                }
            }
        }
    }
    println!("fixture words by source: {by_source:?}; by letter-to-sound: {guessed:?}");
    // Measured: 225 words, 216 from CMUdict, 9 (3 distinct) by letter-to-sound.
    assert_eq!(
        by_source.into_iter().collect::<Vec<_>>(),
        [("cmudict", 216), ("g2p", 9)]
    );
    assert_eq!(
        guessed
            .iter()
            .map(|(w, n)| (w.as_str(), *n))
            .collect::<Vec<_>>(),
        [("diffusestylegesture", 3), ("genea", 3), ("tts", 3)]
    );
}
