//! The demo corpus's procedural motion: a deterministic gesture model driven
//! by the exact phone alignment and the audio, so that the corpus has a known,
//! learnable (but not trivial) speech-to-motion relation.
//!
//! Rules (all angles in degrees, times in seconds; see data/demo/README.md):
//! - No idle motion (breathing, sway): with phases drawn per recording,
//!   nothing in the speech predicts it, and it kept even the generator's own
//!   conditional mean further from natural motion (FGD) than mismatched
//!   motion (data/demo/README.md). The root stands still.
//! - Phrases are runs of words with pauses shorter than `PHRASE_PAUSE_S`
//!   between them. Each phrase draws its active hand: right, left or both.
//!   The active arms rise into gesture space over `RAISE_S` ending at the
//!   phrase's first word, and every arm retracts to rest over `RETRACT_S` in
//!   a pause of at least `RETRACT_PAUSE_S` (and at the end).
//! - Beats: every primary-stressed vowel (stress 1) of a content word
//!   triggers a down-up stroke of the active hand(s): minimum-jerk down, then
//!   up, lasting 0.2-0.4 s (drawn), timed so that the downstroke's speed peak
//!   falls on the vowel's onset; its amplitude grows with the local loudness
//!   (RMS over 100 ms around the onset, against the recording's median).
//! - Head: a small nod on each stressed content word, a larger one at every
//!   sentence end.
//! - The root stands at 95 cm (its OFFSET is zero, the position channels carry it).
//! - Every component is smooth (sinusoids and minimum-jerk curves), so the
//!   motion has no discontinuities; angles stay inside `JOINT_LIMITS`.
//!
//! Owns the demo corpus's motion model only (`gesture demo-motion` writes its
//! BVH files); no stage uses it, and it must not touch tables or files.

use gesture_formats::bvh::{Bvh, Channel, Joint};
use gesture_formats::textgrid::{TextGrid, is_silence};

pub const FPS: f64 = 60.0;
const PHRASE_PAUSE_S: f64 = 0.5;
const RETRACT_PAUSE_S: f64 = 0.9;
const RAISE_S: f64 = 0.45;
const RETRACT_S: f64 = 0.6;
/// Where the arm that does not beat goes in a phrase, as a share of gesture
/// space: with the active one, so that the phrase's drawn hand (which no
/// input can predict) decides only which hand beats harder, not the
/// posture. At 0.35 (the first version) the drawn hand set most of the arm
/// variance and no model could beat the mean pose on the demo.
const SUPPORT_LEVEL: f64 = 1.0;
/// The other arm's beats, as a share of the active arm's.
const SUPPORT_BEAT: f64 = 0.5;
const BEAT_AMPLITUDE_DEG: f64 = 14.0;
const NOD_DEG: f64 = 3.0;
const SENTENCE_NOD_DEG: f64 = 7.0;

/// Words that get no beat: articles, pronouns, auxiliaries, prepositions, conjunctions.
const FUNCTION_WORDS: &[&str] = &[
    "a", "an", "the", "and", "or", "but", "so", "of", "to", "in", "on", "at", "by", "for", "with",
    "from", "as", "is", "are", "was", "were", "be", "been", "it", "its", "this", "that", "these",
    "those", "we", "you", "i", "he", "she", "they", "them", "us", "our", "your", "their", "his",
    "her", "me", "my", "do", "does", "did", "have", "has", "had", "will", "can", "if", "than",
    "then", "there", "what", "which", "who", "how", "not", "no", "just", "up", "into",
];

/// The skeleton: Trinity joint names and proportions (cm), ZXY rotations,
/// 6-channel root, character facing +Z with Y up.
pub fn skeleton() -> Vec<Joint> {
    let spec: [(&str, Option<usize>, [f64; 3]); 24] = [
        ("Hips", None, [0.0, 0.0, 0.0]),
        ("Spine", Some(0), [0.0, 8.0, -1.0]),
        ("Spine1", Some(1), [0.0, 9.0, 0.0]),
        ("Spine2", Some(2), [0.0, 9.0, 0.0]),
        ("Spine3", Some(3), [0.0, 9.0, 0.0]),
        ("Neck", Some(4), [0.0, 11.0, 1.0]),
        ("Neck1", Some(5), [0.0, 5.0, 0.0]),
        ("Head", Some(6), [0.0, 6.0, 1.0]),
        ("RightShoulder", Some(4), [-3.0, 7.0, 0.0]),
        ("RightArm", Some(8), [-15.0, 0.0, 0.0]),
        ("RightForeArm", Some(9), [-28.0, 0.0, 0.0]),
        ("RightHand", Some(10), [-25.0, 0.0, 0.0]),
        ("LeftShoulder", Some(4), [3.0, 7.0, 0.0]),
        ("LeftArm", Some(12), [15.0, 0.0, 0.0]),
        ("LeftForeArm", Some(13), [28.0, 0.0, 0.0]),
        ("LeftHand", Some(14), [25.0, 0.0, 0.0]),
        ("RightUpLeg", Some(0), [-9.0, -4.0, 0.0]),
        ("RightLeg", Some(16), [0.0, -42.0, 0.0]),
        ("RightFoot", Some(17), [0.0, -42.0, 0.0]),
        ("RightToeBase", Some(18), [0.0, -6.0, 13.0]),
        ("LeftUpLeg", Some(0), [9.0, -4.0, 0.0]),
        ("LeftLeg", Some(20), [0.0, -42.0, 0.0]),
        ("LeftFoot", Some(21), [0.0, -42.0, 0.0]),
        ("LeftToeBase", Some(22), [0.0, -6.0, 13.0]),
    ];
    let rot = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let mut first = 0;
    spec.iter()
        .enumerate()
        .map(|(i, (name, parent, offset))| {
            let channels = if i == 0 {
                let mut c = vec![Channel::Xposition, Channel::Yposition, Channel::Zposition];
                c.extend(rot.iter().copied());
                c
            } else {
                rot.clone()
            };
            let leaf = !spec.iter().any(|(_, p, _)| *p == Some(i));
            let j = Joint {
                name: name.to_string(),
                parent: *parent,
                offset: *offset,
                first_channel: first,
                end_site: leaf.then_some(match *name {
                    "Head" => [0.0, 18.0, 0.0],
                    "RightHand" => [-10.0, 0.0, 0.0],
                    "LeftHand" => [10.0, 0.0, 0.0],
                    _ => [0.0, 0.0, 5.0],
                }),
                channels,
            };
            first += j.channels.len();
            j
        })
        .collect()
}

/// (joint, channel in ZXY order: 0 = Z, 1 = X, 2 = Y) -> allowed range, degrees.
pub const JOINT_LIMITS: &[(&str, usize, f64, f64)] = &[
    ("RightArm", 0, -10.0, 90.0),
    ("LeftArm", 0, -90.0, 10.0),
    ("RightForeArm", 2, -5.0, 120.0),
    ("LeftForeArm", 2, -120.0, 5.0),
    ("Head", 1, -25.0, 35.0),
    ("Neck", 1, -25.0, 35.0),
];

use gesture_core::rng::Rng;

/// Minimum-jerk interpolation 0 -> 1 over x in [0, 1].
fn min_jerk(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
}

/// Down-and-back stroke profile over [0, 1]: minimum-jerk 0 -> 1 -> 0.
fn stroke(x: f64) -> f64 {
    if !(0.0..=1.0).contains(&x) {
        0.0
    } else if x < 0.5 {
        min_jerk(2.0 * x)
    } else {
        1.0 - min_jerk(2.0 * x - 1.0)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hand {
    Right,
    Left,
    Both,
}

impl Hand {
    /// right | left | both, as the beats file writes it.
    pub fn name(self) -> &'static str {
        match self {
            Hand::Right => "right",
            Hand::Left => "left",
            Hand::Both => "both",
        }
    }

    fn has(self, right: bool) -> bool {
        matches!(
            (self, right),
            (Hand::Both, _) | (Hand::Right, true) | (Hand::Left, false)
        )
    }
}

/// One beat the model placed: the vowel onset it is timed to, and the hand(s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Beat {
    pub onset_s: f64,
    pub duration_s: f64,
    pub amplitude_deg: f64,
    pub hand: Hand,
}

struct Phrase {
    start: f64,
    end: f64,
    hand: Hand,
    retract_after: bool,
}

/// Arm level 0 (rest) .. 1 (gesture space) at time t.
fn arm_level(phrases: &[Phrase], right: bool, t: f64) -> f64 {
    let mut level: f64 = 0.0;
    for p in phrases {
        let target = if p.hand.has(right) {
            1.0
        } else {
            SUPPORT_LEVEL
        };
        let (a, b) = (p.start - RAISE_S, p.start);
        if t < a {
            break;
        }
        level += (target - level) * min_jerk((t - a) / (b - a));
        if p.retract_after {
            let (c, d) = (p.end + 0.15, p.end + 0.15 + RETRACT_S);
            if t >= c {
                level -= level * min_jerk((t - c) / (d - c));
            }
        }
    }
    level
}

/// RMS of `audio` over `[t - 50 ms, t + 50 ms]`.
fn rms_at(audio: &[f32], rate: f64, t: f64) -> f64 {
    let a = ((t - 0.05) * rate).max(0.0) as usize;
    let b = (((t + 0.05) * rate) as usize).min(audio.len());
    if b <= a {
        return 0.0;
    }
    (audio[a..b]
        .iter()
        .map(|&x| f64::from(x) * f64::from(x))
        .sum::<f64>()
        / (b - a) as f64)
        .sqrt()
}

/// Generate a recording's motion from its alignment, audio and sentence ends.
pub fn generate(
    alignment: &TextGrid,
    audio: &[f32],
    rate: u32,
    sentence_ends_s: &[f64],
    seed: u64,
) -> Result<(Bvh, Vec<Beat>), String> {
    let words_tier = alignment
        .tier("words")
        .ok_or("alignment has no words tier")?;
    let phones = &alignment
        .tier("phones")
        .ok_or("alignment has no phones tier")?
        .items;
    let words: Vec<_> = words_tier
        .items
        .iter()
        .filter(|w| !is_silence(&w.text))
        .collect();
    let duration = audio.len() as f64 / f64::from(rate);
    let frames = (duration * FPS).round() as usize;
    let mut rng = Rng::new(seed);

    let mut phrases: Vec<Phrase> = Vec::new();
    for (i, w) in words.iter().enumerate() {
        let new_phrase = i == 0 || w.xmin - words[i - 1].xmax >= PHRASE_PAUSE_S;
        if new_phrase {
            let hand = match (rng.uniform() * 3.0) as u32 {
                0 => Hand::Right,
                1 => Hand::Left,
                _ => Hand::Both,
            };
            phrases.push(Phrase {
                start: w.xmin,
                end: w.xmax,
                hand,
                retract_after: false,
            });
        }
        let p = phrases.last_mut().expect("a phrase");
        p.end = w.xmax;
        p.retract_after = words
            .get(i + 1)
            .is_none_or(|n| n.xmin - w.xmax >= RETRACT_PAUSE_S);
    }

    // Loudness reference: median RMS over the vowel onsets.
    let onsets: Vec<(f64, bool, usize)> = phones
        .iter()
        .filter(|p| p.text.ends_with(['0', '1', '2']))
        .map(|p| {
            let word = words
                .iter()
                .position(|w| p.xmin >= w.xmin - 1e-6 && p.xmax <= w.xmax + 1e-6);
            (p.xmin, p.text.ends_with('1'), word.unwrap_or(usize::MAX))
        })
        .collect();
    let mut levels: Vec<f64> = onsets
        .iter()
        .map(|o| rms_at(audio, f64::from(rate), o.0))
        .collect();
    levels.sort_by(f64::total_cmp);
    let median = levels
        .get(levels.len() / 2)
        .copied()
        .unwrap_or(1.0)
        .max(1e-6);

    let mut beats = Vec::new();
    let mut nods = Vec::new();
    for &(t, primary, w) in &onsets {
        let Some(word) = words.get(w) else { continue };
        let bare = word
            .text
            .trim_matches(|c: char| !c.is_alphanumeric())
            .to_lowercase();
        if !primary || FUNCTION_WORDS.contains(&bare.as_str()) {
            continue;
        }
        let phrase = phrases
            .iter()
            .rev()
            .find(|p| p.start <= t + 1e-9)
            .ok_or("vowel before every phrase")?;
        let loud = (rms_at(audio, f64::from(rate), t) / median).clamp(0.5, 1.6);
        let duration_s = 0.2 + 0.2 * rng.uniform();
        beats.push(Beat {
            onset_s: t,
            duration_s,
            amplitude_deg: BEAT_AMPLITUDE_DEG * loud,
            hand: phrase.hand,
        });
        nods.push((t - 0.1, 0.3, NOD_DEG));
    }
    for &e in sentence_ends_s {
        nods.push((e - 0.25, 0.6, SENTENCE_NOD_DEG));
    }

    let joints = skeleton();
    let idx = |n: &str| {
        joints
            .iter()
            .position(|j| j.name == n)
            .expect("skeleton joint")
    };
    let ch = |n: &str, c: usize| joints[idx(n)].first_channel + if n == "Hips" { 3 + c } else { c };
    let channels: usize = joints.iter().map(|j| j.channels.len()).sum();
    let mut motion = vec![0.0f32; frames * channels];
    for f in 0..frames {
        let t = f as f64 / FPS;
        let v = &mut motion[f * channels..(f + 1) * channels];
        let mut set = |n: &str, c: usize, deg: f64| v[ch(n, c)] = deg as f32;
        let root = joints[0].first_channel;
        // Each arm's level and beat: the phrase's active hand(s) beat at full
        // amplitude, the other arm at SUPPORT_BEAT of it.
        let arm = |right: bool| {
            let beat: f64 = beats
                .iter()
                .map(|b| {
                    let share = if b.hand.has(right) { 1.0 } else { SUPPORT_BEAT };
                    share
                        * b.amplitude_deg
                        * stroke((t - (b.onset_s - b.duration_s / 4.0)) / b.duration_s)
                })
                .sum();
            (arm_level(&phrases, right, t), beat)
        };
        let (right_arm, left_arm) = (arm(true), arm(false));
        // Torso: a forward lean in gesture space and an accent on beats.
        let level = 0.5 * (right_arm.0 + left_arm.0);
        let accent = 0.5 * (right_arm.1 + left_arm.1) / BEAT_AMPLITUDE_DEG;
        set("Spine", 1, 2.0 * level + 1.0 * accent);
        // The chest and the shoulders lifting with their arm's beat.
        set("Spine1", 1, accent);
        set("RightShoulder", 0, 2.0 * right_arm.1 / BEAT_AMPLITUDE_DEG);
        set("LeftShoulder", 0, -2.0 * left_arm.1 / BEAT_AMPLITUDE_DEG);
        // Arms: rest (hanging) to gesture space (forward, elbow bent), plus beats.
        for (right, (level, beat)) in [(true, right_arm), (false, left_arm)] {
            let s = if right { 1.0 } else { -1.0 };
            let (arm, fore, hand) = if right {
                ("RightArm", "RightForeArm", "RightHand")
            } else {
                ("LeftArm", "LeftForeArm", "LeftHand")
            };
            set(arm, 0, s * (80.0 - 22.0 * level + 0.3 * beat));
            set(arm, 2, s * (4.0 + 20.0 * level));
            set(fore, 2, s * (8.0 + 67.0 * level - beat));
            set(hand, 0, s * (5.0 + 0.4 * beat));
        }
        // Head: nods.
        let nod: f64 = nods
            .iter()
            .map(|&(a, d, amp)| amp * stroke((t - a) / d))
            .sum();
        set("Neck", 1, 0.3 * nod);
        set("Head", 1, 0.7 * nod);
        v[root] = 0.0;
        v[root + 1] = 95.0;
        v[root + 2] = 0.0;
    }
    for (n, c, lo, hi) in JOINT_LIMITS {
        let k = ch(n, *c);
        for f in 0..frames {
            let x = &mut motion[f * channels + k];
            if !(f64::from(*x) >= *lo && f64::from(*x) <= *hi) {
                return Err(format!(
                    "{n} channel {c} reaches {x} deg at frame {f}, outside [{lo}, {hi}]"
                ));
            }
        }
    }
    // Four decimals: well below any visible difference, and a third of the file size.
    for x in &mut motion {
        *x = (f64::from(*x) * 1e4).round() as f32 / 1e4;
    }
    Ok((
        Bvh {
            joints,
            frame_time: 1.0 / FPS,
            motion,
        },
        beats,
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use gesture_formats::textgrid::{Interval, Tier, TierKind};

    fn alignment() -> TextGrid {
        let iv = |a: f64, b: f64, t: &str| Interval {
            xmin: a,
            xmax: b,
            text: t.into(),
        };
        TextGrid {
            xmin: 0.0,
            xmax: 4.0,
            tiers: vec![
                Tier {
                    name: "words".into(),
                    kind: TierKind::Interval,
                    xmin: 0.0,
                    xmax: 4.0,
                    items: vec![
                        iv(0.0, 0.5, ""),
                        iv(0.5, 1.0, "gesture"),
                        iv(1.0, 1.2, "the"),
                        iv(1.2, 1.8, "motion"),
                        iv(1.8, 4.0, ""),
                    ],
                },
                Tier {
                    name: "phones".into(),
                    kind: TierKind::Interval,
                    xmin: 0.0,
                    xmax: 4.0,
                    items: vec![
                        iv(0.0, 0.5, "sil"),
                        iv(0.5, 0.6, "JH"),
                        iv(0.6, 0.8, "EH1"),
                        iv(0.8, 1.0, "S"),
                        iv(1.0, 1.1, "DH"),
                        iv(1.1, 1.2, "AH0"),
                        iv(1.2, 1.3, "M"),
                        iv(1.3, 1.5, "OW1"),
                        iv(1.5, 1.8, "N"),
                        iv(1.8, 4.0, "sil"),
                    ],
                },
            ],
        }
    }

    #[test]
    fn beats_go_to_stressed_vowels_of_content_words_and_output_is_deterministic() {
        let audio: Vec<f32> = (0..64000)
            .map(|i| ((i as f32) * 0.05).sin() * 0.3)
            .collect();
        let (b, beats) = generate(&alignment(), &audio, 16000, &[1.8], 7).unwrap();
        assert_eq!(
            beats.iter().map(|b| b.onset_s).collect::<Vec<_>>(),
            vec![0.6, 1.3]
        );
        assert_eq!(b.num_frames(), 240);
        assert_eq!(b.channels_per_frame(), 6 + 23 * 3);
        let (again, _) = generate(&alignment(), &audio, 16000, &[1.8], 7).unwrap();
        assert_eq!(again, b);
        let (other, _) = generate(&alignment(), &audio, 16000, &[1.8], 8).unwrap();
        assert_ne!(other.motion, b.motion);
    }

    #[test]
    fn strokes_are_smooth_down_and_back() {
        assert_eq!(stroke(0.0), 0.0);
        assert_eq!(stroke(0.5), 1.0);
        assert!(stroke(1.0).abs() < 1e-12);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-12);
    }
}
