#!/usr/bin/env bash
# The DAE's training speed against PyTorch in the same run: one fine-tuning
# step at batch 128 and one epoch over 3980 frames (the demo's train split),
# burn (default CPU backend, one thread) beside PyTorch CPU (1 thread, and
# all cores), same network, loss, noise, dropout and optimizer.
# PyTorch goes into a venv cached outside the repo (~/.cache/gesture-bench).
#   usage: pipeline/benches/dae.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$root/pipeline/benches/torch_venv.sh"
cd "$root"
ours=$(cargo bench --quiet -p gesture-stages --bench dae_step 2>/dev/null | tail -1)
theirs=$("$venv/bin/python" pipeline/benches/dae_torch.py 1 "$(nproc)")
python3 - "$ours" "$theirs" <<'PY'
import json, sys
ours = json.loads(sys.argv[1])
ref = [json.loads(l) for l in sys.argv[2].splitlines()]
print("| system | step, batch 128 (ms) | epoch, 3980 frames (s) | burn / this |")
print("|---|---|---|---|")
print(f"| {ours['system']} | {ours['step_ms']:.2f} | {ours['epoch_s']:.3f} | |")
for r in ref:
    print(f"| {r['system']} | {r['step_ms']:.2f} | {r['epoch_s']:.3f} | "
          f"step {ours['step_ms'] / r['step_ms']:.2f}x, epoch {ours['epoch_s'] / r['epoch_s']:.2f}x |")
PY
