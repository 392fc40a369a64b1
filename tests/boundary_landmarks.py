#!/usr/bin/env python3
"""Where a reference and an alignment put phone boundaries, measured against
an acoustic landmark that needs no labels: the onset of low-band energy
(100-900 Hz, 16 ms Hann windows every 1 ms) where a voiceless fricative
(F TH S SH) gives way to a vowel. The onset is the crossing, nearest the
reference boundary, of the level half way (in dB) between the fricative's
median level (15-50 ms before the reference boundary) and the vowel's (15-50
ms after); transitions with less than 10 dB between the two are skipped.

A constant offset between two references of this landmark is a difference
of labelling convention, not of alignment.

usage: boundary_landmarks.py NAME AUDIO_DIR REF_DIR HYP_DIR
prints one line: NAME, the transitions used, and the medians (ms) of
reference minus onset and alignment minus onset."""

import re
import statistics
import sys
import wave
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
from spliced_corpus import read_textgrid  # noqa: E402

VOWELS = set("AA AE AH AO AW AY EH ER EY IH IY OW OY UH UW".split())
FRICATIVES = set("F TH S SH".split())


def base(label):
    return re.sub(r"\d", "", label).upper()


def low_band_db(path):
    with wave.open(str(path)) as w:
        rate = w.getframerate()
        x = np.frombuffer(w.readframes(w.getnframes()), dtype=np.int16).astype(float)
    win, hop = int(0.016 * rate), int(0.001 * rate)
    n = (len(x) - win) // hop
    frames = np.stack([x[i * hop : i * hop + win] for i in range(n)]) * np.hanning(win)
    power = np.abs(np.fft.rfft(frames, axis=1)) ** 2
    freq = np.fft.rfftfreq(win, 1 / rate)
    band = power[:, (freq >= 100) & (freq <= 900)].sum(axis=1)
    return (np.arange(n) * hop + win / 2) / rate, 10 * np.log10(band + 1e-3)


def onsets(audio, ref, hyp):
    t, level = low_band_db(audio)
    ref_phones = read_textgrid(ref)["phones"]
    hyp_phones = read_textgrid(hyp)["phones"]
    for prev, cur in zip(ref_phones, ref_phones[1:]):
        if abs(cur[0] - prev[1]) > 1e-6:
            continue
        if base(prev[2]) not in FRICATIVES or base(cur[2]) not in VOWELS:
            continue
        b = cur[0]
        before = np.median(level[(t > b - 0.05) & (t < b - 0.015)])
        after = np.median(level[(t > b + 0.015) & (t < b + 0.05)])
        if after - before < 10:
            continue
        mid = (before + after) / 2
        near = (t > b - 0.05) & (t < b + 0.05)
        tt, ll = t[near], level[near]
        crossings = [tt[j] for j in range(1, len(tt)) if (ll[j - 1] < mid) != (ll[j] < mid)]
        hyp_starts = [p[0] for p in hyp_phones if base(p[2]) == base(cur[2]) and abs(p[0] - b) < 0.1]
        if not crossings or not hyp_starts:
            continue
        onset = min(crossings, key=lambda c: abs(c - b))
        yield b - onset, min(hyp_starts, key=lambda h: abs(h - b)) - onset


def main():
    name, audio_dir, ref_dir, hyp_dir = sys.argv[1:5]
    pairs = []
    for ref in sorted(Path(ref_dir).glob("*.TextGrid")):
        hyp = Path(hyp_dir) / ref.name
        if hyp.exists():
            pairs += onsets(Path(audio_dir) / f"{ref.stem}.wav", ref, hyp)
    if not pairs:
        sys.exit(f"{name}: no fricative-vowel transitions to measure")
    ref_ms = statistics.median(r for r, _ in pairs) * 1000
    hyp_ms = statistics.median(h for _, h in pairs) * 1000
    print(
        f"{name}: {len(pairs)} fricative-vowel boundaries; median minus the low-band energy "
        f"onset: reference {ref_ms:+.1f} ms, alignment {hyp_ms:+.1f} ms"
    )


if __name__ == "__main__":
    main()
