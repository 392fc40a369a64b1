#!/usr/bin/env bash
# Word embeddings: tokens per second of the native tok2vec (`gesture embed
# --file`, rayon over the texts) against spaCy's nlp.pipe with only tok2vec
# enabled, in the same run, on the demo corpus's sentences repeated REPEAT
# times (default 160). Ours: best of three runs; spaCy: one run each.
# Needs `make build models venv` (spaCy in .venv).
#   usage: pipeline/benches/embed.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
repeat=${REPEAT:-160}
model=${GESTURE_MODELS:-$HOME/.cache/gesture/models}/en_core_web_sm-3.8.0
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
target/release/gesture run --data data/demo --build "$work/build" --until segment >/dev/null 2>&1
.venv/bin/python - "$work/build/segment/sentences" "$work/texts.txt" "$repeat" <<'PY'
import glob, sys
import pyarrow.parquet as pq
texts = [t for f in sorted(glob.glob(sys.argv[1] + "/*.parquet")) for t in pq.read_table(f)["text"].to_pylist()]
open(sys.argv[2], "w", encoding="utf-8").write("\n".join(texts * int(sys.argv[3])) + "\n")
print(f"{len(texts)} sentences x {sys.argv[3]}", file=sys.stderr)
PY
# Ours: the best of three runs (each a fraction of a second; spaCy's runs are
# long enough to time once).
ours() {
  for _ in 1 2 3; do
    RAYON_NUM_THREADS=$1 target/release/gesture embed --model "$model" --file "$work/texts.txt" -o "$work/out.parquet" 2>&1 | grep -o '[0-9]* tokens/s' | cut -d' ' -f1
  done | sort -n | tail -1
}
o1=$(ours 1); o2=$(ours "$(nproc)")
s1=$(.venv/bin/python pipeline/benches/embed_spacy.py "$model" "$work/texts.txt" 1)
s2=$(.venv/bin/python pipeline/benches/embed_spacy.py "$model" "$work/texts.txt" "$(nproc)")
python3 - "$o1" "$o2" "$s1" "$s2" "$(nproc)" <<'PY'
import json, sys
o1, o2 = float(sys.argv[1]), float(sys.argv[2])
s1, s2 = json.loads(sys.argv[3]), json.loads(sys.argv[4])
n = sys.argv[5]
print("| system | threads / processes | tokens/s | ours / this |")
print("|---|---|---|---|")
print(f"| ours (native tok2vec) | 1 | {o1:.0f} | |")
print(f"| ours (native tok2vec) | {n} | {o2:.0f} | |")
print(f"| {s1['system']} | 1 | {s1['tokens_per_s']:.0f} | {o1 / s1['tokens_per_s']:.1f}x (1 vs 1) |")
print(f"| {s2['system']} | {n} | {s2['tokens_per_s']:.0f} | {o2 / s2['tokens_per_s']:.1f}x ({n} vs {n}) |")
PY
