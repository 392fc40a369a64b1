#!/usr/bin/env python3
"""Regenerate the demo corpus's speech, transcripts and reference alignments.

Synthesises every sentence of texts.txt with Festival and the CMU SLT HTS voice,
keeps the exact phone and word times Festival reports, and assembles each
recording as its sentences with seeded pauses between them. Writes, in the
GENEA 2020 layout beside this file:

  Audio/Recording_00N.wav        16 kHz mono 16-bit PCM
  Transcripts/Recording_00N.json Google Speech-to-Text JSON (times rounded to 100 ms)
  Alignments/Recording_00N.TextGrid  exact words and phones tiers (long text form)

Deterministic: the same texts, Festival and voice give the same bytes.
Run through generate.sh, which installs Festival when it is missing. Not run
by `make test`; the generated files are committed.

`generate.py --voice kal_diphone --texts ../unseen/texts.txt --out ../unseen`
makes the aligner's unseen-speaker check set the same way (another voice,
texts not in the demo corpus).
"""

import argparse

import json
import os
import random
import re
import subprocess
import sys
import tempfile
import wave

HERE = os.path.dirname(os.path.abspath(__file__))
RATE = 16000
SEED = 2020
LEAD_S = 0.5  # silence before the first and after the last sentence
PAUSE_S = (0.2, 1.2)  # silence between sentences, uniform
SEGMENT_BREAK_S = 0.9  # a pause at least this long starts a new STT segment...
SEGMENT_MAX = 4  # ...and so does every SEGMENT_MAX-th sentence

# Festival's US phones (cmulex, radio phoneset) -> the 39 ARPAbet phones of
# CMUdict. Vowels get their syllable's stress digit; `ax` is unstressed AH.
PHONE_MAP = {"pau": "sil", "ax": "AH", "axr": "ER", "dx": "T", "el": "L", "em": "M", "en": "N", "nx": "N", "hv": "HH"}
ARPABET = set(
    "AA AE AH AO AW AY B CH D DH EH ER EY F G HH IH IY JH K L M N NG OW OY P R S SH T TH UH UW V W Y Z ZH".split()
)

VOICE = "cmu_us_slt_arctic_hts"
SCHEME = r"""
(define (dump utt file)
  (let ((fd (fopen file "w")))
    (mapcar
      (lambda (s)
        (format fd "S\t%s\t%f\t%s\t%s\n" (item.name s) (item.feat s "end")
          (item.feat s "ph_vc") (item.feat s "R:SylStructure.parent.stress")))
      (utt.relation.items utt 'Segment))
    (let ((tok (utt.relation.first utt 'Token)))
      (while tok
        (format fd "T\t%s\n" (item.name tok))
        (mapcar
          (lambda (w)
            (format fd "W\t%s\t%s\t%s\n" (item.name w)
              (item.feat w "R:SylStructure.daughter1.daughter1.R:Segment.p.end")
              (item.feat w "R:SylStructure.daughtern.daughtern.end")))
          (item.daughters tok))
        (set! tok (item.next tok))))
    (fclose fd)))
(define (say sentence wav info)
  ;; Utterance does not evaluate its argument: build the call.
  (let ((utt (utt.synth (eval (list 'Utterance 'Text sentence)))))
    (utt.wave.resample utt 16000)
    (utt.save.wave utt wav 'riff)
    (dump utt info)))
"""


def read_texts(path):
    recs, cur = [], None
    for line in open(path, encoding="utf-8"):
        line = line.strip()
        if line.startswith("## "):
            cur = (line[3:].strip(), [])
            recs.append(cur)
        elif line and not line.startswith("#"):
            cur[1].append(line)
    return recs


def scheme_string(s):
    return '"' + s.replace("\\", "\\\\").replace('"', '\\"') + '"'


def synthesise(sentences, tmp, voice):
    """Run Festival once over all sentences; returns [(samples, segments, tokens)]."""
    script = [f"(voice_{voice})", SCHEME]
    for i, s in enumerate(sentences):
        script.append(f'(say {scheme_string(s)} "{tmp}/{i}.wav" "{tmp}/{i}.txt")')
    path = os.path.join(tmp, "run.scm")
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(script) + "\n")
    subprocess.run(["festival", "-b", path], check=True)
    out = []
    for i, s in enumerate(sentences):
        with wave.open(f"{tmp}/{i}.wav", "rb") as w:
            assert (w.getframerate(), w.getnchannels(), w.getsampwidth()) == (RATE, 1, 2), s
            samples = w.readframes(w.getnframes())
        segs, toks = [], []
        for line in open(f"{tmp}/{i}.txt", encoding="utf-8"):
            f = line.rstrip("\n").split("\t")
            if f[0] == "S":
                segs.append((f[1], float(f[2]), f[3] == "+", f[4]))
            elif f[0] == "T":
                toks.append((f[1], []))
            elif f[0] == "W" and float(f[3]) > 0:
                toks[-1][1].append((f[1], float(f[2]), float(f[3])))
        out.append((samples, segs, toks, s))
    return out


def arpabet(name, vowel, stress):
    p = PHONE_MAP.get(name, name.upper())
    if p == "sil":
        return p
    if p not in ARPABET:
        raise SystemExit(f"Festival phone '{name}' has no ARPAbet mapping; add it to PHONE_MAP")
    if vowel:
        p += "0" if name == "ax" else (stress if stress in "012" else "0")
    return p


def assemble(rec_id, synthesised, rng):
    """Concatenate sentences with pauses; return audio bytes, words, phones, sentence spans."""
    audio = bytearray(b"\x00\x00" * int(LEAD_S * RATE))
    t = LEAD_S
    words, phones, spans, gaps = [], [], [], []
    for k, (samples, segs, toks, text) in enumerate(synthesised):
        # Keep the speech between the leading and the trailing pau.
        speech = [j for j, s in enumerate(segs) if s[0] != "pau"]
        first, last = speech[0], speech[-1]
        a = segs[first - 1][1] if first > 0 else 0.0
        b = segs[last][1]
        ia, ib = round(a * RATE), round(b * RATE)
        offset = t - ia / RATE
        audio += samples[2 * ia : 2 * ib]
        prev_end = a
        for j in range(first, last + 1):
            name, end, vowel, stress = segs[j]
            phones.append((prev_end + offset, end + offset, arpabet(name, vowel, stress)))
            prev_end = end
        written = text.split()
        spoken = [tk for tk in toks if tk[1]]
        if len(written) != len(spoken):
            raise SystemExit(f"{rec_id}: '{text}': {len(written)} written tokens, Festival spoke {len(spoken)}")
        # Word bounds are phone bounds: snap Festival's word times (printed
        # with other precision) to the nearest phone boundary of the sentence.
        bounds = [a + offset] + [segs[j][1] + offset for j in range(first, last + 1)]
        snap = lambda x: min(bounds, key=lambda b: abs(b - x))
        for w, (_, ws) in zip(written, spoken):
            words.append((snap(ws[0][1] + offset), snap(ws[-1][2] + offset), w, k))
        spans.append((t, t + (ib - ia) / RATE))
        t += (ib - ia) / RATE
        if k + 1 < len(synthesised):
            gap = rng.uniform(*PAUSE_S)
            n = round(gap * RATE)
            gaps.append(n / RATE)
            audio += b"\x00\x00" * n
            t += n / RATE
    audio += b"\x00\x00" * int(LEAD_S * RATE)
    return bytes(audio), words, phones, spans, gaps, len(audio) / 2 / RATE


def stt_time(x):
    # Google's Duration strings: "1.5s", "2s", rounded to 100 ms.
    return f"{round(x, 1):g}s"


def transcript(words, gaps):
    segments, current, sentences_in = [], [], 0
    for i, (a, b, w, k) in enumerate(words):
        current.append({"start_time": stt_time(a), "end_time": stt_time(b), "word": w})
        last_of_sentence = i + 1 == len(words) or words[i + 1][3] != k
        if last_of_sentence:
            sentences_in += 1
            if i + 1 < len(words) and (gaps[k] >= SEGMENT_BREAK_S or sentences_in == SEGMENT_MAX):
                segments.append(current)
                current, sentences_in = [], 0
    segments.append(current)
    results = []
    for ws in segments:
        text = " ".join(re.sub(r"[^\w'-]", "", w["word"]).lower() for w in ws)
        results.append({"alternatives": [{"transcript": text, "confidence": 0.92, "words": ws}], "language_code": "en-us"})
    return json.dumps(results, indent=1) + "\n"


def textgrid(duration, words, phones):
    def tier(name, items):
        out = [f'    item [{name[0]}]:', '        class = "IntervalTier" ', f'        name = "{name[1]}" ',
               '        xmin = 0 ', f'        xmax = {duration:.6f} ', f'        intervals: size = {len(items)} ']
        for n, (a, b, label) in enumerate(items, 1):
            label = label.replace('"', '""')
            out += [f'        intervals [{n}]:', f'            xmin = {a:.6f} ', f'            xmax = {b:.6f} ', f'            text = "{label}" ']
        return out

    def fill(items, silence):
        out, t = [], 0.0
        for a, b, label in items:
            if a > t + 1e-9:
                out.append((t, a, silence))
            out.append((a, b, label))
            t = b
        if duration > t + 1e-9:
            out.append((t, duration, silence))
        return out

    word_items = fill([(a, b, re.sub(r"^[^\w]+|[^\w]+$", "", w)) for a, b, w, _ in words], "")
    phone_items = fill(phones, "sil")
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', '', 'xmin = 0 ', f'xmax = {duration:.6f} ',
             'tiers? <exists> ', 'size = 2 ', 'item []: ']
    lines += tier((1, "words"), word_items) + tier((2, "phones"), phone_items)
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[1])
    ap.add_argument("--voice", default=VOICE)
    ap.add_argument("--texts", default=os.path.join(HERE, "texts.txt"))
    ap.add_argument("--out", default=HERE)
    args = ap.parse_args()
    out_dir = args.out
    recs = read_texts(args.texts)
    for sub in ("Audio", "Transcripts", "Alignments"):
        os.makedirs(os.path.join(out_dir, sub), exist_ok=True)
    rng = random.Random(SEED)
    total = 0.0
    with tempfile.TemporaryDirectory() as tmp:
        for rec_id, sentences in recs:
            synthesised = synthesise(sentences, tmp, args.voice)
            audio, words, phones, spans, gaps, duration = assemble(rec_id, synthesised, rng)
            with wave.open(os.path.join(out_dir, "Audio", f"{rec_id}.wav"), "wb") as w:
                w.setnchannels(1)
                w.setsampwidth(2)
                w.setframerate(RATE)
                w.writeframes(audio)
            with open(os.path.join(out_dir, "Transcripts", f"{rec_id}.json"), "w", encoding="utf-8") as f:
                f.write(transcript(words, gaps))
            with open(os.path.join(out_dir, "Alignments", f"{rec_id}.TextGrid"), "w", encoding="utf-8") as f:
                f.write(textgrid(duration, words, phones))
            total += duration
            print(f"{rec_id}: {len(sentences)} sentences, {duration:.1f} s", file=sys.stderr)
    print(f"total {total / 60:.1f} min", file=sys.stderr)


if __name__ == "__main__":
    main()
