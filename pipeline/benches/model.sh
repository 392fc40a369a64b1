#!/usr/bin/env bash
# The gesture model's training speed against PyTorch in the same run: one
# step of the paper's network (31-frame windows of 412 inputs; forward,
# backward, Adam) at batch 128 and 512, burn (default CPU backend,
# `gesture bench-step`) with the fused LSTM layer and with the per-step one,
# beside PyTorch CPU (1 thread, and all cores), and the epoch times they
# imply for the demo's train split (3,980 windows, 32 steps at batch 128)
# and the GENEA 2020 corpus (about 288,000 windows, 2,250 steps at 128).
# PyTorch goes into a venv cached outside the repo (~/.cache/gesture-bench).
#   usage: pipeline/benches/model.sh [BATCH...]   (default: 128 512)
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$root/pipeline/benches/torch_venv.sh"
cd "$root"
cargo build --release --quiet --workspace
batches=("$@")
[ ${#batches[@]} -gt 0 ] || batches=(128 512)
rows=()
for batch in "${batches[@]}"; do
  steps=10
  [ "$batch" -le 128 ] || steps=5
  rows+=("$(target/release/gesture bench-step --model bilstm --batch "$batch" --steps "$steps" --json)")
  rows+=("$(target/release/gesture bench-step --model bilstm --lstm unfused --batch "$batch" --steps "$steps" --json)")
  while read -r line; do rows+=("$line"); done \
    < <("$venv/bin/python" pipeline/benches/model_torch.py "$batch" 1 "$(nproc)")
done
python3 - "${rows[@]}" <<'PY'
import json, sys
rows = [json.loads(a) for a in sys.argv[1:]]
print("| batch | system | step (ms) | windows/s | GENEA epoch, 288k windows (min) | fused burn / this |")
print("|---|---|---|---|---|---|")
for batch in sorted({r["batch"] for r in rows}):
    group = [r for r in rows if r["batch"] == batch]
    fused = next(r for r in group if "fused" in r["system"])
    for r in group:
        ratio = "" if r is fused else f"{fused['step_ms'] / r['step_ms']:.2f}x"
        per_s = batch / r["step_ms"] * 1e3
        print(f"| {batch} | {r['system']} | {r['step_ms']:.0f} | {per_s:.0f} | "
              f"{288000 / per_s / 60:.1f} | {ratio} |")
PY
