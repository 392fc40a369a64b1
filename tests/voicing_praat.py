"""Voicing and F0 of ours against Praat's autocorrelation pitch tracker
(parselmouth `to_pitch_ac`, 75-500 Hz, its default voicing and silence
thresholds), frame by frame at 100 fps on the same 16 kHz audio.

usage: voicing_praat.py GESTURE CONFIG|- WAV...
Each WAV is mixed down, resampled to 16 kHz (scipy's polyphase filter) and
written once; `GESTURE audio-features --fps 100` and Praat both read that.
Our frame m covers 25 ms from m * 10 ms; it is compared with Praat's frame
nearest its centre. Prints one JSON line per file: frames compared, voiced
shares, agreement, the two kinds of disagreement, and on the frames both
call voiced the median relative F0 error and the share of gross (> 20%)
errors. Used by tests/audio.rs and pipeline/benches/voicing.sh.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import parselmouth
import pyarrow.parquet as pq
import scipy.io.wavfile as wavfile
from scipy.signal import resample_poly

gesture, config = sys.argv[1], sys.argv[2]
tmp = tempfile.mkdtemp()
for wav in sys.argv[3:]:
    rate, x = wavfile.read(wav)
    scale = {np.dtype("int16"): 32768.0, np.dtype("int32"): 2147483648.0}.get(x.dtype, 1.0)
    x = x.astype(np.float64) / scale
    if x.ndim > 1:
        x = x.mean(axis=1)
    if rate != 16000:
        g = np.gcd(rate, 16000)
        x = resample_poly(x, 16000 // g, rate // g)
    p16 = os.path.join(tmp, "a.wav")
    wavfile.write(p16, 16000, (np.clip(x, -1, 1) * 32767).astype(np.int16))
    out = os.path.join(tmp, "a.parquet")
    cmd = [gesture, "audio-features", p16, "-o", out, "--fps", "100"]
    if config != "-":
        cmd += ["--config", config]
    subprocess.run(cmd, check=True, capture_output=True)
    t = pq.read_table(out).to_pydict()
    ours_v = np.array(t["voiced"]) > 0.5
    ours_f0 = np.exp(np.array(t["log_f0"], dtype=np.float64))
    centre = np.array(t["time_s"]) + 0.0125
    pitch = parselmouth.Sound(x, 16000).to_pitch_ac(time_step=0.01, pitch_floor=75, pitch_ceiling=500)
    pf = pitch.selected_array["frequency"]
    pt = pitch.xs()
    k = np.clip(np.round((centre - pt[0]) / 0.01).astype(int), 0, len(pt) - 1)
    inside = (centre >= pt[0] - 0.005) & (centre <= pt[-1] + 0.005)
    pv = (pf[k] > 0)[inside]
    ov = ours_v[inside]
    both = pv & ov
    err = np.abs(ours_f0[inside][both] - pf[k][inside][both]) / pf[k][inside][both]
    print(json.dumps({
        "file": os.path.basename(wav),
        "frames": int(inside.sum()),
        "praat_voiced": float(pv.mean()),
        "ours_voiced": float(ov.mean()),
        "agreement": float((pv == ov).mean()),
        "praat_only": float((pv & ~ov).mean()),
        "ours_only": float((ov & ~pv).mean()),
        "median_f0_error": float(np.median(err)) if len(err) else None,
        "gross_f0_errors": float((err > 0.2).mean()) if len(err) else None,
    }))
