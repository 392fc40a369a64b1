//! The pitch tracker on real speech against Praat (issue 18): on every
//! real-speech fixture (the Trinity clip, ZEGGS, the LibriVox utterances)
//! our voiced/unvoiced decision agrees with Praat's autocorrelation tracker
//! (parselmouth, its defaults over 75-500 Hz) on at least 90% of the 10 ms
//! frames, and where both call a frame voiced the median F0 error is below
//! 2% and gross errors (> 20%) below 2%. `tests/voicing_praat.py` compares.

use std::path::Path;
use std::process::Command;

use gesture_test_support as support;

const BIN: &str = env!("CARGO_BIN_EXE_gesture");

#[test]
fn voicing_and_f0_agree_with_praat_on_real_speech() {
    let test = "voicing_and_f0_agree_with_praat_on_real_speech";
    let Some(fx) = support::fixtures_with(
        test,
        &["trinity-audio", "zeggs-067", "librivox-pocketsphinx"],
    ) else {
        return;
    };
    let Some(py) = support::python_with(test, &["parselmouth", "scipy", "pyarrow"]) else {
        return;
    };
    let mut wavs = vec![
        fx.join("trinity-audio/audio3_20sec.wav"),
        fx.join("zeggs-067/067_Speech_2_x_1_0.wav"),
    ];
    let mut librivox: Vec<_> = std::fs::read_dir(fx.join("librivox-pocketsphinx"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "wav"))
        .collect();
    librivox.sort();
    assert_eq!(librivox.len(), 5, "{librivox:?}");
    wavs.extend(librivox);
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/voicing_praat.py");
    let o = Command::new(&py)
        .arg(&script)
        .arg(BIN)
        .arg("-")
        .args(&wavs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let lines: Vec<serde_json::Value> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), wavs.len());
    for d in &lines {
        let get = |k: &str| d[k].as_f64().unwrap_or(f64::NAN);
        assert!(get("frames") > 250.0, "{d}");
        assert!(get("agreement") >= 0.90, "voicing agreement: {d}");
        assert!(get("median_f0_error") < 0.02, "median F0 error: {d}");
        assert!(get("gross_f0_errors") < 0.02, "gross F0 errors: {d}");
    }
}
