#!/usr/bin/env bash
# The gesture model's training speed against PyTorch in the same run: one
# step at batch 128 of the paper's network (31-frame windows of 412 inputs;
# forward, backward, Adam), burn (default CPU backend, `gesture bench-step`) beside PyTorch CPU (1
# thread, and all cores), and the epoch times they imply for the demo's
# train split (3,980 windows, 32 steps) and the GENEA 2020 corpus (about
# 288,000 windows, 2,250 steps). PyTorch goes into a venv cached outside the
# repo (~/.cache/gesture-bench).
#   usage: pipeline/benches/model.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$root/pipeline/benches/torch_venv.sh"
cd "$root"
cargo build --release --quiet --workspace
ours=$(target/release/gesture bench-step --model bilstm --batch 128 --steps 10 --json)
theirs=$("$venv/bin/python" pipeline/benches/model_torch.py 1 "$(nproc)")
python3 - "$ours" "$theirs" <<'PY'
import json, sys
ours = json.loads(sys.argv[1])
ref = [json.loads(l) for l in sys.argv[2].splitlines()]
print("| system | step, batch 128 (ms) | demo epoch, 32 steps (s) | GENEA epoch, 2,250 steps (min) | burn / this |")
print("|---|---|---|---|---|")
def row(r, ratio):
    print(f"| {r['system']} | {r['step_ms']:.0f} | {r['step_ms'] * 32 / 1e3:.1f} | "
          f"{r['step_ms'] * 2250 / 6e4:.1f} | {ratio} |")
row(ours, "")
for r in ref:
    row(r, f"{ours['step_ms'] / r['step_ms']:.2f}x")
PY
