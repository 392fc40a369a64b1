#!/usr/bin/env python3
"""A transcript for audio that has none (the ZEGGS fixture), from
pocketsphinx 5.1.1's default US English model, uncorrected: an ASR
transcript like the Google Speech-to-Text ones GENEA ships, only worse. And
a mismatched twin: the same segments and word times with other words (a
text's words in order), for the mismatch cut-off.

Both are written as Google STT JSON: one result per stretch of speech
between pauses of at least 0.4 s, word times rounded to 0.1 s as Google's.

usage: asr_transcript.py AUDIO.wav OTHER_TEXT OUT_DIR
writes OUT_DIR/<stem>.json and OUT_DIR/<stem>_other_words.json."""

import json
import re
import sys
import wave
from pathlib import Path

from pocketsphinx import Decoder

PAUSE_S = 0.4


def recognise(path):
    with wave.open(str(path)) as w:
        rate, data = w.getframerate(), w.readframes(w.getnframes())
    d = Decoder(samprate=rate)
    d.start_utt()
    d.process_raw(data, full_utt=True)
    d.end_utt()
    # Pronunciation variants are "word(2)"; fillers and silences are <...> / [...].
    words = [(re.sub(r"\(\d+\)$", "", s.word), s.start_frame / 100, (s.end_frame + 1) / 100) for s in d.seg()]
    return [w for w in words if not w[0].startswith(("<", "["))]


def stt_json(words):
    segments = [[words[0]]]
    for prev, cur in zip(words, words[1:]):
        if cur[1] - prev[2] >= PAUSE_S:
            segments.append([])
        segments[-1].append(cur)
    t = lambda s: f"{round(s, 1):.1f}s"  # noqa: E731
    return [
        {
            "alternatives": [
                {
                    "transcript": " ".join(w for w, _, _ in seg),
                    "confidence": 0.9,
                    "words": [{"start_time": t(a), "end_time": t(b), "word": w} for w, a, b in seg],
                }
            ]
        }
        for seg in segments
    ]


def main():
    audio, other_text, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
    out.mkdir(parents=True, exist_ok=True)
    words = recognise(audio)
    if not words:
        sys.exit(f"{audio}: pocketsphinx recognised no words")
    other = [re.sub(r"[^a-z']", "", w.lower()) for w in other_text.read_text().split()]
    other = [w for w in other if w]
    swapped = [(other[k % len(other)], a, b) for k, (_, a, b) in enumerate(words)]
    (out / f"{audio.stem}.json").write_text(json.dumps(stt_json(words), indent=1))
    (out / f"{audio.stem}_other_words.json").write_text(json.dumps(stt_json(swapped), indent=1))
    print(f"{audio.name}: {len(words)} words recognised")


if __name__ == "__main__":
    main()
