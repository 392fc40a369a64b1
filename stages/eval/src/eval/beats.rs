//! Beat timing: how well a system's wrist motion keeps time with known
//! beats (the demo corpus plants one on every stressed content word; its
//! generator writes them to `Beats/<recording>.csv`).
//!
//! The score is a rank of the right timing among wrong ones. Per sentence,
//! the summed wrist speed (both hands, hip-centred, cm/s) is correlated
//! (Pearson) with a train of Gaussian bumps (`BUMP_S` wide) at the beat
//! onsets, and with the same train shifted by each of `LAGS` (0.25 to 1 s
//! either way). The sentence scores the share of shifted trains the true one
//! correlates better with (ties count one half); the score is the mean over
//! sentences with a beat. 1: the motion moves fastest on the beats and
//! nowhere else; 0.5: motion unrelated to the beats (any timing fits as well)
//! or a still pose. Counting speed peaks near onsets is not enough: at about
//! three peaks a second, unrelated motion has one near almost every onset
//! too; the shifted trains compare the same motion against other timings.
//!
//! Owns the beats file format ([`parse_beats`], [`beats_csv`]) and the
//! score ([`BeatTally`]); positions come from [`super::positions`].

use super::positions::Positions;
use gesture_core::error::InputError;

/// Std of the Gaussian bump at each onset, s.
pub const BUMP_S: f64 = 0.05;
/// The wrong timings: the beat train shifted by 0.25, 0.30, ... 1.0 s, either way.
pub fn lags() -> Vec<f64> {
    (5..=20)
        .flat_map(|k| [0.05 * k as f64, -0.05 * k as f64])
        .collect()
}
/// The corpus folder of beats files, `<recording>.csv`.
pub const BEATS_DIR: &str = "Beats";
/// The wrists whose speeds are summed (the Trinity skeleton's names).
pub const WRISTS: [&str; 2] = ["RightHand", "LeftHand"];
/// The same under the smplx names (SMPL-X / SMPL-H builds).
pub const SMPL_WRISTS: [&str; 2] = ["right_wrist", "left_wrist"];

/// One planted beat.
#[derive(Debug, Clone, PartialEq)]
pub struct BeatMark {
    /// Onset from the recording's start, s.
    pub onset_s: f64,
    /// right | left | both.
    pub hand: String,
}

const HEADER: &str = "onset_s,hand";

/// A beats file: header `onset_s,hand`, then one beat per line.
pub fn parse_beats(text: &str, file: &str) -> Result<Vec<BeatMark>, InputError> {
    let mut lines = text.lines().enumerate();
    match lines.next() {
        Some((_, h)) if h.trim() == HEADER => {}
        _ => {
            return Err(
                InputError::at("line 1", format!("expected the header `{HEADER}`")).in_file(file),
            );
        }
    }
    let mut out = Vec::new();
    for (i, line) in lines {
        if line.trim().is_empty() {
            continue;
        }
        let bad = |m: String| InputError::at(format!("line {}", i + 1), m).in_file(file);
        let (t, hand) = line
            .split_once(',')
            .ok_or_else(|| bad(format!("`{line}` is not `onset_s,hand`")))?;
        let onset_s: f64 = t
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite() && *v >= 0.0)
            .ok_or_else(|| bad(format!("onset `{t}` is not a time in seconds")))?;
        let hand = hand.trim();
        if !matches!(hand, "right" | "left" | "both") {
            return Err(bad(format!("hand `{hand}` is not right, left or both")));
        }
        out.push(BeatMark {
            onset_s,
            hand: hand.to_string(),
        });
    }
    Ok(out)
}

/// `beats` as a beats file.
pub fn beats_csv(beats: &[BeatMark]) -> String {
    let mut s = format!("{HEADER}\n");
    for b in beats {
        s.push_str(&format!("{:.4},{}\n", b.onset_s, b.hand));
    }
    s
}

/// Sentences scored so far.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct BeatTally {
    /// Sum of the sentences' scores.
    pub sum: f64,
    pub sentences: usize,
    pub beats: usize,
}

/// Pearson correlation; None when either side is constant.
fn pearson(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    (saa > 1e-12 && sbb > 1e-12).then(|| sab / (saa * sbb).sqrt())
}

impl BeatTally {
    /// The score, None without a sentence that has a beat.
    pub fn score(&self) -> Option<f64> {
        (self.sentences > 0).then(|| self.sum / self.sentences as f64)
    }

    /// Count one sentence: `pos` starting at `start_s` (recording time),
    /// `onsets` in recording time (a sentence without one inside is skipped).
    pub fn add(&mut self, pos: &Positions, start_s: f64, onsets: &[f64]) -> Result<(), InputError> {
        let wrists: Vec<usize> = [WRISTS, SMPL_WRISTS]
            .iter()
            .find_map(|pair| {
                pair.iter()
                    .map(|w| pos.joint(w))
                    .collect::<Option<Vec<_>>>()
            })
            .ok_or_else(|| {
                InputError::new(format!(
                    "beat timing needs the wrists among the evaluated joints: {} or {}",
                    WRISTS.join(" and "),
                    SMPL_WRISTS.join(" and ")
                ))
            })?;
        let n = pos.frames();
        if n < 3 {
            return Ok(());
        }
        let width = pos.width();
        let at = |f: usize, j: usize, k: usize| pos.values[f * width + j * 3 + k];
        let speed: Vec<f64> = (0..n)
            .map(|f| {
                let (a, b) = (f.saturating_sub(1), (f + 1).min(n - 1));
                let dt = (b - a) as f64 / pos.fps;
                wrists
                    .iter()
                    .map(|&j| {
                        let d: f64 = (0..3).map(|k| (at(b, j, k) - at(a, j, k)).powi(2)).sum();
                        d.sqrt() / dt
                    })
                    .sum()
            })
            .collect();
        let end_s = start_s + (n - 1) as f64 / pos.fps;
        let inside = onsets
            .iter()
            .filter(|&&t| t >= start_s && t <= end_s)
            .count();
        if inside == 0 {
            return Ok(());
        }
        let train = |lag: f64| -> Vec<f64> {
            (0..n)
                .map(|f| {
                    let t = start_s + f as f64 / pos.fps;
                    onsets
                        .iter()
                        .map(|o| (-0.5 * ((t - o - lag) / BUMP_S).powi(2)).exp())
                        .sum()
                })
                .collect()
        };
        let truth = pearson(&speed, &train(0.0));
        let lags = lags();
        let wins: f64 = lags
            .iter()
            .map(|&l| match (truth, pearson(&speed, &train(l))) {
                (Some(a), Some(b)) if a > b => 1.0,
                (Some(a), Some(b)) if a < b => 0.0,
                (Some(_), None) => 1.0,
                (None, Some(_)) => 0.0,
                _ => 0.5,
            })
            .sum();
        self.sum += wins / lags.len() as f64;
        self.sentences += 1;
        self.beats += inside;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Both wrists at rest but for a bump of speed at each of `bumps` (s).
    fn moving(frames: usize, bumps: &[f64]) -> Positions {
        let fps = 20.0;
        let mut values = Vec::new();
        for f in 0..frames {
            let t = f as f64 / fps;
            let y: f64 = bumps
                .iter()
                .map(|b| 5.0 * (1.0 + ((t - b) / 0.05).tanh()))
                .sum();
            for _ in 0..2 {
                values.extend([0.0, y, 0.0]);
            }
        }
        Positions {
            joints: WRISTS.map(String::from).to_vec(),
            fps,
            values,
        }
    }

    #[test]
    fn motion_on_the_beats_scores_high_unrelated_and_still_motion_one_half() {
        let onsets = [1.0, 2.2, 3.1, 4.5];
        let mut on = BeatTally::default();
        on.add(&moving(120, &onsets), 0.0, &onsets).unwrap();
        assert!(on.score().unwrap() > 0.95, "{:?}", on.score());
        // Motion a third of a second late ranks the true timing below most shifts.
        let late: Vec<f64> = onsets.iter().map(|o| o + 0.35).collect();
        let mut off = BeatTally::default();
        off.add(&moving(120, &late), 0.0, &onsets).unwrap();
        assert!(off.score().unwrap() < 0.5, "{:?}", off.score());
        let mut still = BeatTally::default();
        still.add(&moving(120, &[]), 0.0, &onsets).unwrap();
        assert_eq!(still.score(), Some(0.5));
        assert_eq!(still.beats, 4);
        // Onsets outside the sentence do not count; a sentence later in the
        // recording is matched in recording time.
        let mut later = BeatTally::default();
        let shifted: Vec<f64> = onsets.iter().map(|o| o + 10.0).collect();
        later.add(&moving(120, &onsets), 10.0, &shifted).unwrap();
        assert_eq!(later.score(), on.score());
    }

    #[test]
    fn beats_files_round_trip_and_bad_lines_are_named() {
        let b = vec![
            BeatMark {
                onset_s: 1.25,
                hand: "right".into(),
            },
            BeatMark {
                onset_s: 2.5,
                hand: "both".into(),
            },
        ];
        assert_eq!(parse_beats(&beats_csv(&b), "x.csv").unwrap(), b);
        let e = parse_beats("onset_s,hand\n1.0,right\nx,left\n", "Beats/a.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("Beats/a.csv") && e.contains("line 3"), "{e}");
        let e = parse_beats("onset_s,hand\n1.0,nose\n", "b.csv")
            .unwrap_err()
            .to_string();
        assert!(e.contains("line 2") && e.contains("nose"), "{e}");
    }
}
