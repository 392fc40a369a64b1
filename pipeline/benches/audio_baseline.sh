#!/usr/bin/env bash
# The audio baseline's Python extractor beside ours, on the same files, in one
# run: python_speech_features MFCC + parselmouth (Praat) pitch and intensity,
# installed in a throwaway venv (not by the tests). Prints the real-time
# factor of each on the 20 s, 44.1 kHz stereo Trinity clip, and the
# per-coefficient correlation of our MFCCs with python_speech_features' on
# 16 kHz speech (same conventions: Hamming window, 26 filters, 26 cepstra,
# lifter 22, energy in c0).
#   usage: pipeline/benches/audio_baseline.sh FIXTURES_DIR
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
python3 -m venv "$work/venv"
"$work/venv/bin/pip" install --quiet --disable-pip-version-check python_speech_features==0.6 praat-parselmouth==0.4.6 numpy scipy pyarrow==26.0.1
trinity="$fx/trinity-audio/audio3_20sec.wav"
speech16="$fx/zeggs-067/067_Speech_2_x_1_0.wav"
"$gesture" audio-features "$speech16" -o "$work/ours100.parquet" --fps 100 2>/dev/null
"$work/venv/bin/python" - "$gesture" "$trinity" "$speech16" "$work" <<'PY'
import subprocess, sys, time
import numpy as np, parselmouth, pyarrow.parquet as pq
import scipy.io.wavfile as wavfile
from python_speech_features import mfcc
gesture, trinity, speech16, work = sys.argv[1:5]

def python_baseline(path):
    rate, x = wavfile.read(path)
    x = x.astype(np.float64)
    if x.ndim > 1:
        x = x.mean(axis=1)
    nfft = 512
    while nfft < int(round(0.025 * rate)):
        nfft *= 2
    m = mfcc(x, rate, winlen=0.025, winstep=0.01, numcep=26, nfilt=26, nfft=nfft, winfunc=np.hamming)
    snd = parselmouth.Sound(x / 32768.0, sampling_frequency=rate)
    pitch = snd.to_pitch(time_step=0.01, pitch_floor=75, pitch_ceiling=500)
    intensity = snd.to_intensity(minimum_pitch=75, time_step=0.01)
    return m, pitch.selected_array["frequency"], intensity.values

def best_of(fn, n=5):
    times = []
    for _ in range(n):
        t = time.perf_counter(); fn(); times.append(time.perf_counter() - t)
    return min(times)

seconds = wavfile.read(trinity)[1].shape[0] / wavfile.read(trinity)[0]
py = best_of(lambda: python_baseline(trinity))
# Ours, as a user runs it (process start, WAV read, Parquet write included).
ours = best_of(lambda: subprocess.run([gesture, "audio-features", trinity, "-o", f"{work}/t.parquet"], check=True, capture_output=True))
print(f"Python baseline (python_speech_features + parselmouth), 44.1 kHz stereo: {seconds / py:7.0f}x real time")
print(f"gesture audio-features (whole command, one core):                     {seconds / ours:7.0f}x real time")
print(f"ratio: {py / ours:.1f}x faster")

rate, x = wavfile.read(speech16)
# Same scale as ours (full scale = 1): the eps floor of silent frames then agrees too.
ref = mfcc(x.astype(np.float64) / 32768.0, rate, winlen=0.025, winstep=0.01, numcep=26, nfilt=26, nfft=512, winfunc=np.hamming)
t = pq.read_table(f"{work}/ours100.parquet")
got = np.array(t.column("mfcc").to_pylist())
n = min(len(ref), len(got))
corr = [np.corrcoef(ref[:n, k], got[:n, k])[0, 1] for k in range(26)]
print(f"MFCC vs python_speech_features on {speech16.split('/')[-1]} ({n} frames): per-coefficient correlation min {min(corr):.6f}, mean {np.mean(corr):.6f}; max abs diff {np.abs(ref[:n] - got[:n]).max():.2e}")
PY
