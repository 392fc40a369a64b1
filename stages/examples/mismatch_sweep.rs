//! The mismatch test's open choices on natural motion (the README's sweep):
//! `cargo run --release -p gesture-stages --example mismatch_sweep --
//! MOTION_DIR AUDIO_DIR JOINTS [PIECES]` reads every `.bvh` / `.npz` in
//! MOTION_DIR with `NAME.wav` in AUDIO_DIR, the beat joints' local
//! rotations (JOINTS comma-separated, the root first and left out, as
//! `gesture evaluate`) at 20 fps; with PIECES, each take is cut into that
//! many equal pieces (rotations and speech together). For each smoothing
//! and activity (linear speed ratios, or `ln(ratio + floor)`) it prints
//! natural motion's win share with its 95% bootstrap interval (B = 1000,
//! seed 1, pieces drawn).

use std::collections::BTreeMap;
use std::path::Path;

use gesture_eval::eval::bootstrap::interval;
use gesture_eval::eval::mismatch::{
    Agreement, BeatRotations, BeatSequences, mean_angular_speeds, mismatch, speech_envelope,
};
use gesture_eval::eval::speech::SPEECH_RATE;
use gesture_eval::eval::uncertainty::Units;
use gesture_motion::source::SourceMotion;

const FPS: f64 = 20.0;

type Take = (String, BeatRotations, Vec<f32>);

fn read(motion_dir: &Path, audio_dir: &Path, joints: &[String]) -> Result<Vec<Take>, String> {
    let mut names: Vec<_> = std::fs::read_dir(motion_dir)
        .map_err(|e| format!("{}: {e}", motion_dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "bvh" || x == "npz"))
        .collect();
    names.sort();
    let mut out = Vec::new();
    for path in names {
        let file = path.display().to_string();
        let bytes = std::fs::read(&path).map_err(|e| format!("{file}: {e}"))?;
        let m = SourceMotion::parse(&file, &bytes).map_err(|e| format!("{file}: {e}"))?;
        let ids = m
            .select_joints(&joints[1..])
            .map_err(|e| format!("{file}: {e}"))?;
        let g = m.sample_on_grid(&ids, FPS, m.grid_frames(FPS));
        let all: Vec<usize> = (0..ids.len()).collect();
        let stem = path.file_stem().unwrap_or_default().to_string_lossy();
        let wav = audio_dir.join(format!("{stem}.wav"));
        let wav_bytes = std::fs::read(&wav).map_err(|e| format!("{}: {e}", wav.display()))?;
        let (y, sr) = gesture_formats::wav::read_mono(&wav_bytes)
            .map_err(|e| format!("{}: {e}", wav.display()))?;
        let y = gesture_signal::audio::resample(&y, sr, SPEECH_RATE)
            .map_err(|e| format!("{}: {e}", wav.display()))?;
        out.push((
            stem.to_string(),
            BeatRotations::select(&g.expmap, ids.len(), &all, FPS),
            y,
        ));
    }
    Ok(out)
}

/// Each take cut into `n` equal pieces.
fn cut(takes: Vec<Take>, n: usize) -> Vec<Take> {
    let mut out = Vec::new();
    for (stem, r, y) in takes {
        let (frames, width) = (r.frames(), 3 * r.joints);
        let per = frames / n;
        for k in 0..n {
            let (f0, f1) = (k * per, (k + 1) * per);
            let s0 = (f0 as f64 / FPS * f64::from(SPEECH_RATE)) as usize;
            let s1 = ((f1 as f64 / FPS * f64::from(SPEECH_RATE)) as usize).min(y.len());
            let piece = BeatRotations {
                fps: r.fps,
                joints: r.joints,
                expmap: r.expmap[f0 * width..f1 * width].to_vec(),
            };
            out.push((format!("{stem}_p{:02}", k + 1), piece, y[s0..s1].to_vec()));
        }
    }
    out
}

fn main() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 3 {
        return Err("usage: mismatch_sweep MOTION_DIR AUDIO_DIR JOINTS [PIECES]".into());
    }
    let joints: Vec<String> = args[2].split(',').map(str::to_string).collect();
    let mut takes = read(Path::new(&args[0]), Path::new(&args[1]), &joints)?;
    if let Some(n) = args.get(3) {
        let n: usize = n.parse().map_err(|_| format!("PIECES: not a count: {n}"))?;
        takes = cut(takes, n);
    }
    let seqs: BeatSequences = takes
        .iter()
        .map(|(s, r, _)| (s.clone(), r.clone()))
        .collect();
    let mean = mean_angular_speeds(seqs.values());
    let units = Units::new(seqs.keys().cloned().collect(), 1000, 1);
    println!("{} sequences", seqs.len());
    println!("| smoothing | linear | ln(+0.01) | ln(+0.1) | ln(+1) |");
    println!("|---|---|---|---|---|");
    for sigma_s in [0.05, 0.1, 0.25, 0.5, 1.0] {
        let mut cells = Vec::new();
        for floor in [None, Some(0.01), Some(0.1), Some(1.0)] {
            let a = Agreement { sigma_s, floor };
            let envelopes: BTreeMap<String, Vec<f64>> = takes
                .iter()
                .map(|(s, r, y)| (s.clone(), speech_envelope(y, r.frames(), r.fps, &a)))
                .collect();
            let m = mismatch(&seqs, &envelopes, &mean, &a);
            let v = m.wins.values().sum::<f64>() / m.wins.len().max(1) as f64;
            cells.push(match interval(&units.mean(&m.wins)) {
                Some(i) => format!("{v:.3} [{:.3}, {:.3}]", i.low, i.high),
                None => format!("{v:.3}"),
            });
        }
        println!("| {sigma_s} s | {} |", cells.join(" | "));
    }
    Ok(())
}
