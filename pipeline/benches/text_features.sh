#!/usr/bin/env bash
# Speed of the text_features stage on one hour of aligned speech: the demo
# corpus (5.7 min, 7 recordings) repeated 11 times under new names (62.7
# min, 77 recordings), its TextGrids imported, everything up to the word
# alignments and embeddings built first (untimed); then `gesture run --only text_features`
# timed from a clean text_features folder, three times, on all cores and on
# one. Target: <= 5 s on 2 cores.
#   usage: pipeline/benches/text_features.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=$(mktemp -d)
trap '[ -n "${KEEP_WORK:-}" ] || rm -rf "$work"' EXIT
data="$work/hour"
mkdir -p "$data"/{Audio,Transcripts,Alignments}
n=0
for copy in $(seq 1 11); do
  for i in $(seq 1 7); do
    n=$((n + 1))
    src=$(printf 'Recording_%03d' "$i"); dst=$(printf 'Recording_%03d' "$n")
    ln -s "$root/data/demo/Audio/$src.wav" "$data/Audio/$dst.wav"
    ln -s "$root/data/demo/Transcripts/$src.json" "$data/Transcripts/$dst.json"
    ln -s "$root/data/demo/Alignments/$src.TextGrid" "$data/Alignments/$dst.TextGrid"
  done
done
provider=spacy
[ -f "${GESTURE_MODELS:-$HOME/.cache/gesture/models}/en_core_web_sm-3.8.0/config.cfg" ] || provider=none
printf '[align]\nimport_textgrids = "Alignments"\n[embeddings]\nprovider = "%s"\n' "$provider" > "$data/corpus.toml"
frames=$("$gesture" run --data "$data" --build "$work/build" --until text_features 2>&1 | grep '^\[text_features\] [0-9]* sentences' | grep -o '[0-9]* frames')
timed() {
  local threads=$1 best=""
  for _ in 1 2 3; do
    rm -rf "$work/build/text_features"
    local start end
    start=$(date +%s.%N)
    RAYON_NUM_THREADS=$threads "$gesture" run --data "$data" --build "$work/build" --only text_features > /dev/null 2>&1
    end=$(date +%s.%N)
    best=$(python3 -c "import sys; t=$end-$start; b='$best'; print(f'{min(t, float(b)) if b else t:.3f}')")
  done
  echo "$best"
}
all=$(timed "$(nproc)"); one=$(timed 1)
echo "text_features, 62.7 min of aligned speech (77 recordings, $frames, embeddings: $provider):"
echo "  $(nproc) threads: $all s (best of 3)   1 thread: $one s"
