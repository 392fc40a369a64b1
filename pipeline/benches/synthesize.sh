#!/usr/bin/env bash
# `gesture synthesize` speed once the binary and the models are loaded: the
# demo-trained build (made here if missing) on data/unseen's two recordings
# (another voice, other texts), with the transcript, with the words as plain
# text (aligned over the whole file first) and with no words (audio-only
# model); the median of 5 runs each, from the command's own timing line.
# Then the same with the paper's network (31-frame windows, 512/128 widths,
# every input group; trained for one epoch on the demo, for its speed only).
# Budget (issue 17): <= 2 s per minute of speech on 2 cores.
#   usage: pipeline/benches/synthesize.sh [BUILD]   (default build/demo)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
cd "$root"
build=${1:-build/demo}
g=target/release/gesture
$g run --data data/demo --build "$build" >/dev/null 2>&1
paper=$build-paper-network
rm -rf "$paper"; cp -r "$build" "$paper"
cat > "$paper.toml" <<'TOML'
[model]
inputs = ["phone", "frame_position", "questions", "context", "embedding", "structure", "stress", "audio"]
window = 31
dense = 512
hidden = 128
context = 128
epochs = 1
TOML
$g run --config "$paper.toml" --data data/demo --build "$paper" --until render >/dev/null 2>&1
text() { python3 -c 'import json,sys; d=json.load(open(sys.argv[1])); d=d["results"] if isinstance(d, dict) else d; print(" ".join(w["word"] for r in d for w in r["alternatives"][0]["words"]))' "$1"; }
echo "| network | input | words | speech (s) | median time (s) | per minute of speech (s) | real-time factor |"
echo "|---|---|---|---|---|---|---|"
for net in demo paper; do
b=$build; [ $net = paper ] && b=$paper
for id in Unseen_001 Unseen_002; do
  wav=data/unseen/Audio/$id.wav; json=data/unseen/Transcripts/$id.json
  for mode in transcript text none; do
    case $mode in
      transcript) args=(--transcript "$json");;
      text) args=(--text "$(text "$json")");;
      none) args=();;
    esac
    line=$($g synthesize "$wav" "${args[@]}" --build "$b" -o /tmp/gesture-bench-synth.bvh --repeat 5)
    python3 - "$net" "$id" "$mode" "$line" <<'PY'
import re, sys
net, id_, mode, out = sys.argv[1:]
speech = float(re.search(r": ([0-9.]+) s of speech", out).group(1))
t = float(re.search(r"time: ([0-9.]+) s", out).group(1))
print(f"| {net} | {id_} | {mode} | {speech:.1f} | {t:.3f} | {60 * t / speech:.2f} | {speech / t:.0f}x |")
PY
  done
done
done
rm -rf /tmp/gesture-bench-synth.bvh "$paper" "$paper.toml"
