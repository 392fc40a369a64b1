use super::*;

const SMALL: &str = "HIERARCHY\r\nROOT Hips\r\n{\r\n\tOFFSET 0 90 0\r\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n\tJOINT Spine\r\n\t{\r\n\t\tOFFSET 0 10 0\r\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\r\n\t\tEnd Site\r\n\t\t{\r\n\t\t\tOFFSET 0 5 0\r\n\t\t}\r\n\t}\r\n}\r\nMOTION\r\nFrames: 2\r\nFrame Time: 0.0166667\r\n1 2 3 4 5 6 7 8 9\r\n-1 -2 -3 -4 -5 -6 -7 -8 -9\r\n";

#[test]
fn parses_hierarchy_and_frames_with_crlf_and_tabs() {
    let b = parse(SMALL).unwrap();
    assert_eq!(b.joints.len(), 2);
    assert_eq!(b.joints[1].parent, Some(0));
    assert_eq!(b.joints[1].first_channel, 6);
    assert_eq!(b.joints[1].end_site, Some([0.0, 5.0, 0.0]));
    assert_eq!(b.channels_per_frame(), 9);
    assert_eq!(b.num_frames(), 2);
    assert_eq!(b.frame(1)[8], -9.0);
    assert!((b.fps() - 60.0).abs() < 1e-3);
}

fn err_of(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn truncated_file_names_the_frame_count() {
    let cut = &SMALL[..SMALL.rfind("-1 -2").unwrap()];
    let e = err_of(cut);
    assert!(
        e.contains("declares 2 frames, the file ends after 1 complete ones"),
        "{e}"
    );
    // Cut in the middle of a line, or of a number.
    let e = err_of(&cut[..cut.len() - 9]);
    assert_eq!(
        e,
        "line 19: truncated: 'Frames:' declares 2 frames, the file ends after 0 complete ones"
    );
    let e = err_of(&SMALL[..SMALL.len() - 4]);
    assert!(e.starts_with("line 20: truncated"), "{e}");
}

#[test]
fn wrong_channel_count_names_the_line() {
    let bad = SMALL.replace("-1 -2 -3 -4 -5 -6 -7 -8 -9", "-1 -2 -3");
    assert_eq!(
        err_of(&bad),
        "line 20: frame 2 has 3 values, the hierarchy declares 9 channels"
    );
}

#[test]
fn garbage_numbers_and_nan_are_rejected_with_their_line() {
    let bad = SMALL.replace("1 2 3 4", "1 2 x 4");
    assert_eq!(err_of(&bad), "line 19: expected a number, found 'x'");
    let bad = SMALL.replace("1 2 3 4", "1 2 NaN 4");
    assert!(err_of(&bad).starts_with("line 19: channel value is not finite"));
}

#[test]
fn header_errors() {
    assert!(err_of("").contains("empty file"));
    assert!(err_of("HIERARCHY\nROOT Hips\n{\n").contains("file ends early"));
    let bad = SMALL.replace(
        "Zrotation Xrotation Yrotation\r\n\t\tEnd",
        "Zrot Xrotation Yrotation\r\n\t\tEnd",
    );
    assert!(err_of(&bad).contains("line 9: unknown channel 'Zrot'"));
    // CHANNELS promises three names and lists two.
    let bad = SMALL.replace(
        "CHANNELS 3 Zrotation Xrotation Yrotation",
        "CHANNELS 3 Zrotation Xrotation",
    );
    assert_eq!(
        err_of(&bad),
        "line 10: unknown channel 'End' (expected X/Y/Z position or rotation)"
    );
    let bad = SMALL.replace("Frames: 2", "Frames: two");
    assert!(err_of(&bad).starts_with("line 17: expected a frame count"));
    let bad = SMALL.replace("Frame Time: 0.0166667", "Frame Time: 0");
    assert!(err_of(&bad).contains("Frame Time must be positive"));
    let extra = format!("{SMALL}1 2 3 4 5 6 7 8 9\n");
    assert!(err_of(&extra).contains("more frame lines"));
}

#[test]
fn write_then_parse_is_identity() {
    let b = parse(SMALL).unwrap();
    let text = write(&b);
    assert_eq!(parse(&text).unwrap(), b);
    assert!(text.contains("Frame Time: 0.0166667\n"), "{text}");
    assert!(
        text.contains(
            "\tJOINT Spine\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
        ),
        "{text}"
    );
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(2000))]
    #[test]
    fn any_f32_channel_value_survives_write_and_parse(v in proptest::num::f32::NORMAL | proptest::num::f32::SUBNORMAL | proptest::num::f32::ZERO) {
        let mut b = parse(SMALL).unwrap();
        b.motion[4] = v;
        let back = parse(&write(&b)).unwrap();
        proptest::prop_assert_eq!(back.motion[4].to_bits(), v.to_bits());
    }

    #[test]
    fn never_panics_on_arbitrary_bytes(bytes in proptest::collection::vec(proptest::num::u8::ANY, 0..400)) {
        let _ = parse(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn never_panics_on_mutated_files(cut in 0usize..SMALL.len(), junk in "[ -~\\n]{0,12}") {
        let mut s = SMALL[..cut].to_string();
        s.push_str(&junk);
        s.push_str(&SMALL[cut..]);
        let _ = parse(&s);
    }
}
