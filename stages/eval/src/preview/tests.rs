use super::*;
use gesture_formats::bvh::parse;

/// A two-joint arm waving about z for `frames` frames at 20 fps.
fn waving(frames: usize) -> Bvh {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n JOINT Head\n {\n  OFFSET 0 50 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  End Site\n  {\n   OFFSET 0 20 0\n  }\n }\n JOINT RightArm\n {\n  OFFSET -20 40 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  JOINT RightHand\n  {\n   OFFSET -30 0 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n  }\n }\n}\nMOTION\n",
    );
    text += &format!("Frames: {frames}\nFrame Time: 0.05\n");
    for f in 0..frames {
        let a = 40.0 * (f as f64 * 0.3).sin();
        text += &format!("0 100 0 0 0 0 0 0 0 {a:.3} 0 0 0 0 0\n");
    }
    parse(&text).unwrap()
}

fn words() -> Vec<WordSpan> {
    vec![WordSpan {
        label: "hello".into(),
        start_s: 0.2,
        end_s: 0.6,
    }]
}

#[test]
fn frame_times_cover_the_motion_at_the_preview_rate() {
    let p = PreviewParams::default();
    assert_eq!(frame_times(&p, 1.0).len(), 10);
    assert_eq!(frame_times(&p, 1.01).len(), 11);
    let p = PreviewParams {
        start_s: 0.5,
        end_s: Some(0.8),
        fps: 20.0,
        ..PreviewParams::default()
    };
    assert_eq!(frame_times(&p, 9.0), vec![0.5, 0.55, 0.6, 0.65, 0.7, 0.75]);
}

#[test]
fn the_gif_decodes_with_one_frame_per_preview_time_and_the_figures_move() {
    let (a, b) = (waving(40), waving(30));
    let w = words();
    let scene = Scene {
        motions: vec![
            Motion {
                name: "natural",
                bvh: &a,
            },
            Motion {
                name: "predicted",
                bvh: &b,
            },
        ],
        words: &w,
        loudness: Some(Loudness::of(&[0.1; 32_000], 16_000)),
    };
    let (bytes, count) = gif(&scene, &PreviewParams::default()).unwrap();
    assert_eq!(count, 20, "2 s (the longer motion) at 10 fps");
    let mut options = ::gif::DecodeOptions::new();
    options.set_color_output(::gif::ColorOutput::Indexed);
    let mut d = options.read_info(bytes.as_slice()).unwrap();
    assert_eq!((d.width(), d.height()), (720, 30 + 220 + 64));
    let mut decoded = 0;
    let mut moved = 0;
    while let Some(f) = d.read_next_frame().unwrap() {
        assert_eq!(f.delay, 10);
        if decoded > 0 && f.width * f.height > 100 {
            moved += 1;
        }
        decoded += 1;
    }
    assert_eq!(decoded, 20);
    assert!(moved >= 15, "only {moved} frames changed");
}

#[test]
fn the_contact_sheet_stacks_its_frames_and_bad_params_are_named() {
    let a = waving(40);
    let scene = Scene {
        motions: vec![Motion {
            name: "one",
            bvh: &a,
        }],
        words: &[],
        loudness: None,
    };
    let png = contact_sheet(&scene, &PreviewParams::default()).unwrap();
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let reader = decoder.read_info().unwrap();
    let info = reader.info();
    assert_eq!((info.width, info.height), (360, 4 * (30 + 220 + 24)));
    let bad = PreviewParams {
        start_s: 5.0,
        ..PreviewParams::default()
    };
    let e = gif(&scene, &bad).unwrap_err();
    assert!(e.to_string().contains("preview.start_s"), "{e}");
    let none = Scene {
        motions: vec![],
        words: &[],
        loudness: None,
    };
    assert!(gif(&none, &PreviewParams::default()).is_err());
}

#[test]
fn quantised_colours_come_back_close() {
    let pal = palette();
    let rgb = [
        255, 255, 255, 0, 0, 0, 31, 119, 180, 200, 30, 30, 245, 245, 245,
    ];
    let mut idx = Vec::new();
    quantise(&rgb, &mut idx);
    for (px, &i) in rgb.chunks(3).zip(&idx) {
        for c in 0..3 {
            let d = (i32::from(px[c]) - i32::from(pal[usize::from(i) * 3 + c])).abs();
            assert!(
                d <= 26,
                "{px:?} -> {:?}",
                &pal[usize::from(i) * 3..usize::from(i) * 3 + 3]
            );
        }
    }
    assert_eq!(idx[0], 255);
    assert_eq!(idx[1], 216);
}

#[test]
fn a_label_that_would_run_into_the_one_before_goes_on_the_row_above() {
    let a = waving(40);
    let w = vec![
        WordSpan {
            label: "the".into(),
            start_s: 1.0,
            end_s: 1.06,
        },
        WordSpan {
            label: "river".into(),
            start_s: 1.06,
            end_s: 1.4,
        },
    ];
    let scene = Scene {
        motions: vec![Motion {
            name: "one",
            bvh: &a,
        }],
        words: &w,
        loudness: None,
    };
    let p = PreviewParams {
        start_s: 1.5,
        end_s: Some(1.55),
        ..PreviewParams::default()
    };
    let mut shot = None;
    frames(&scene, &p, &mut |rgb, size| {
        shot = Some((rgb.to_vec(), size));
        Ok(())
    })
    .unwrap();
    let (rgb, (width, _)) = shot.unwrap();
    // The strip starts under the title (30) and the view (220); its word
    // line lies 14 px above its bottom (64 px down).
    let (top, baseline) = (250, 250 + 64 - 14);
    let x_of = |s: f64| ((s - 1.5) * 170.0 + f64::from(width) / 2.0) as usize;
    // The lowest dark (text) pixel above the word line in columns `xs`.
    let lowest_ink = |xs: std::ops::Range<usize>| {
        (top..baseline - 2)
            .filter(|&y| {
                xs.clone().any(|x| {
                    let i = (y * width as usize + x) * 3;
                    rgb[i..i + 3].iter().all(|&c| c < 140)
                })
            })
            .max()
    };
    // "the" is about 15 px wide: its first letter, and "river" past its end.
    let the = lowest_ink(x_of(1.0)..x_of(1.0) + 4).expect("'the' is drawn");
    let river = lowest_ink(x_of(1.0) + 20..x_of(1.0) + 30).expect("'river' is drawn");
    assert!(the >= baseline - 8, "'the' sits on the first row: {the}");
    assert!(river <= baseline - 18, "'river' moved up a row: {river}");
}
