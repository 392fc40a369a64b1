#!/usr/bin/env python3
"""Aligner test sets with known truth, spliced from the demo corpus (issue 18).

  spliced_corpus.py pauses DEMO OUT    silences of 0.3-1.5 s inserted between
                                       chosen words inside sentences
  spliced_corpus.py fillers DEMO OUT   untranscribed speech inserted between
                                       chosen words: "um"-like fillers cut from
                                       the voice's own AH and M phones, a
                                       repeated word, a word the transcript omits
  spliced_corpus.py score OUT HYP      boundary errors next to every splice

DEMO is data/demo (16 kHz WAV, Google STT JSON, exact Festival TextGrids).
OUT gets Audio/, Transcripts/ (the original words, times shifted as Google
would report them, 100 ms), Alignments/ (the exact words and phones shifted;
inserted silence is `sil`, inserted speech an empty word over `spn`) and
splices.json: per recording, the index (among the non-empty reference words)
of the word before each splice. `score` compares HYP/<recording>.TextGrid
(e.g. from `gesture align`) with the reference at the end of the word before
each splice and the start of the word after it, and prints one line per
tolerance. Deterministic: Python's random.Random seeded per recording.
"""

import difflib
import json
import os
import random
import re
import sys
import wave

RATE = 16000
PAUSE_S = (0.3, 1.5)
SPLICES_PER_SENTENCE = 2
# Minimum gap the reference may already have at a chosen boundary (none:
# the two words touch), so every splice is a new pause or a new noise.
TOUCH_S = 1e-6


def read_textgrid(path):
    """{tier name: [(xmin, xmax, text)]} of a long-form TextGrid."""
    tiers, cur, item = {}, None, None
    for line in open(path, encoding="utf-8"):
        line = line.strip()
        m = re.match(r'name = "(.*)"', line)
        if m:
            cur = tiers.setdefault(m.group(1), [])
            continue
        m = re.match(r"(xmin|xmax) = ([-0-9.e]+)", line)
        if m and cur is not None and item is not None:
            item[m.group(1)] = float(m.group(2))
            continue
        if line.startswith("intervals ["):
            item = {}
            continue
        m = re.match(r'text = "(.*)"\s*$', line)
        if m and item is not None:
            cur.append((item["xmin"], item["xmax"], m.group(1).replace('""', '"')))
            item = None
    return tiers


def write_textgrid(path, duration, tiers):
    lines = ['File type = "ooTextFile"', 'Object class = "TextGrid"', "", "xmin = 0 ",
             f"xmax = {duration:.6f} ", "tiers? <exists> ", f"size = {len(tiers)} ", "item []: "]
    for k, (name, items) in enumerate(tiers, 1):
        lines += [f"    item [{k}]:", '        class = "IntervalTier" ', f'        name = "{name}" ',
                  "        xmin = 0 ", f"        xmax = {duration:.6f} ", f"        intervals: size = {len(items)} "]
        for n, (a, b, text) in enumerate(items, 1):
            text = text.replace('"', '""')
            lines += [f"        intervals [{n}]:", f"            xmin = {a:.6f} ",
                      f"            xmax = {b:.6f} ", f'            text = "{text}" ']
    with open(path, "w", encoding="utf-8") as f:
        f.write("\n".join(lines) + "\n")


def stt_time(x):
    return f"{round(x, 1):g}s"


def parse_stt(x):
    return float(x.rstrip("s"))


def read_wav(path):
    with wave.open(path) as w:
        assert w.getframerate() == RATE and w.getnchannels() == 1 and w.getsampwidth() == 2, path
        return w.readframes(w.getnframes())


def candidates(words, stt_words):
    """Indices i (non-empty words) where word i and i+1 touch inside a sentence."""
    out = []
    for i in range(len(words) - 1):
        written = stt_words[i]["word"]
        if written.endswith((".", "?", "!")):
            continue  # a sentence ends here
        if abs(words[i + 1][0] - words[i][1]) <= TOUCH_S:
            out.append(i)
    return out


def sentence_of(stt_words):
    """Sentence number of every word (sentences end in . ? !)."""
    out, k = [], 0
    for w in stt_words:
        out.append(k)
        if w["word"].endswith((".", "?", "!")):
            k += 1
    return out


def insertions(kind, rng, audio, phones, words, i):
    """(samples bytes, phone items relative to 0) to insert after word i."""
    if kind == "pause":
        n = round(rng.uniform(*PAUSE_S) * RATE)
        return b"\x00\x00" * n, [(0.0, n / RATE, "sil")]
    cut = lambda a, b: audio[2 * round(a * RATE):2 * round(b * RATE)]
    if kind == "um":
        vowels = [p for p in phones if p[2].startswith("AH") and p[1] - p[0] >= 0.06]
        nasals = [p for p in phones if p[2] == "M" and p[1] - p[0] >= 0.05]
        parts = [rng.choice(vowels), rng.choice(vowels), rng.choice(nasals)]
        return b"".join(cut(a, b) for a, b, _ in parts), None
    if kind == "repeat":
        a, b, _ = words[i]
        return cut(a, b), None
    # "omitted": a short word from elsewhere in the recording, not in the transcript.
    short = [w for w in words if w[2].lower() in ("and", "the", "so", "a", "but", "you") and w[1] - w[0] >= 0.08]
    a, b, _ = rng.choice(short)
    return cut(a, b), None


def splice(demo, out, mode):
    for sub in ("Audio", "Transcripts", "Alignments"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    kinds = ["pause"] if mode == "pauses" else ["um", "repeat", "omitted"]
    listing = {}
    for name in sorted(os.listdir(os.path.join(demo, "Audio"))):
        rec = name[:-4]
        rng = random.Random(f"{mode}-{rec}")
        audio = read_wav(os.path.join(demo, "Audio", name))
        tg = read_textgrid(os.path.join(demo, "Alignments", f"{rec}.TextGrid"))
        phones = [p for p in tg["phones"] if p[2] != "sil"]
        words = [w for w in tg["words"] if w[2]]
        stt = json.load(open(os.path.join(demo, "Transcripts", f"{rec}.json"), encoding="utf-8"))
        stt_words = [w for r in stt for w in r["alternatives"][0]["words"]]
        assert len(stt_words) == len(words), rec
        sentence = sentence_of(stt_words)
        by_sentence = {}
        for i in candidates(words, stt_words):
            by_sentence.setdefault(sentence[i], []).append(i)
        chosen = sorted(i for c in by_sentence.values() for i in rng.sample(c, min(SPLICES_PER_SENTENCE, len(c))))
        # Build the new audio and the shift of every time.
        pieces, cuts, at = [], [], 0  # cuts: (original time, inserted seconds, phone items)
        for k, i in enumerate(chosen):
            t = words[i][1]
            data, items = insertions(kinds[k % len(kinds)], rng, audio, phones, words, i)
            s = round(t * RATE)
            pieces += [audio[2 * at:2 * s], data]
            at = s
            cuts.append((t, len(data) / 2 / RATE, items))
        pieces.append(audio[2 * at:])
        new_audio = b"".join(pieces)

        def shift(x, after=True):
            # Times at a cut (within half a sample, where the audio was cut)
            # move with what follows (after=True) or stay.
            d, near = 0.0, 0.5 / RATE
            for c, dur, _ in cuts:
                if x > c + near or (after and abs(x - c) <= near):
                    d += dur
            return x + d

        def shifted_tier(items, phone_tier):
            out_items = []
            for a, b, text in items:
                out_items.append((shift(a), shift(b, after=False), text))
            for c, dur, ph in cuts:
                start = shift(c, after=False)
                label = (ph[0][2] if ph else "spn") if phone_tier else ""
                out_items.append((start, start + dur, label))
            out_items.sort()
            return [(a, b, t) for a, b, t in out_items if b > a + 1e-9]

        duration = len(new_audio) / 2 / RATE
        ref_words = shifted_tier(tg["words"], False)
        ref_phones = shifted_tier(tg["phones"], True)
        write_textgrid(os.path.join(out, "Alignments", f"{rec}.TextGrid"), duration,
                       [("words", ref_words), ("phones", ref_phones)])
        for r in stt:
            for w in r["alternatives"][0]["words"]:
                a, b = parse_stt(w["start_time"]), parse_stt(w["end_time"])
                w["start_time"], w["end_time"] = stt_time(shift(a)), stt_time(shift(b, after=False))
        with open(os.path.join(out, "Transcripts", f"{rec}.json"), "w", encoding="utf-8") as f:
            f.write(json.dumps(stt, indent=1) + "\n")
        with wave.open(os.path.join(out, "Audio", name), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(RATE)
            w.writeframes(new_audio)
        listing[rec] = chosen
    with open(os.path.join(out, "splices.json"), "w", encoding="utf-8") as f:
        json.dump(listing, f, indent=1)
        f.write("\n")
    n = sum(len(v) for v in listing.values())
    print(f"{mode}: {n} splices in {len(listing)} recordings -> {out}", file=sys.stderr)


def score(out, hyp):
    listing = json.load(open(os.path.join(out, "splices.json"), encoding="utf-8"))
    errors, missing = [], 0
    for rec, chosen in listing.items():
        ref = [w for w in read_textgrid(os.path.join(out, "Alignments", f"{rec}.TextGrid"))["words"] if w[2]]
        got = [w for w in read_textgrid(os.path.join(hyp, f"{rec}.TextGrid"))["words"] if w[2]]
        # Match the words by label (the aligner may spell "40" as "forty").
        norm = lambda s: re.sub(r"[^\w]", "", s.lower())
        m = difflib.SequenceMatcher(None, [norm(w[2]) for w in ref], [norm(w[2]) for w in got], autojunk=False)
        pair = {a + k: b + k for a, b, n in m.get_matching_blocks() for k in range(n)}
        for i in chosen:
            for r, side in ((i, 1), (i + 1, 0)):
                if r in pair:
                    errors.append(abs(ref[r][side] - got[pair[r]][side]))
                else:
                    missing += 1
    n = len(errors) + missing
    mae = 1000 * sum(errors) / max(len(errors), 1)
    shares = "; ".join(f"{100 * sum(e <= t / 1000 + 1e-9 for e in errors) / max(n, 1):5.1f}% <= {t} ms"
                       for t in (10, 25, 50, 100))
    print(f"boundaries next to a splice: {n}; mean abs error {mae:5.1f} ms; {shares}")
    if missing:
        print(f"({missing} of them next to a word the alignment does not have)")


def main():
    if len(sys.argv) != 4 or sys.argv[1] not in ("pauses", "fillers", "score"):
        raise SystemExit(__doc__)
    if sys.argv[1] == "score":
        score(sys.argv[2], sys.argv[3])
    else:
        splice(sys.argv[2], sys.argv[3], sys.argv[1])


if __name__ == "__main__":
    main()
