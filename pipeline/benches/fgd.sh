#!/usr/bin/env bash
# The FGD autoencoder's training step against PyTorch in the same run: batch
# 64, windows of 60 and 30 frames, burn (default CPU backend, one thread)
# beside PyTorch CPU (1 thread, and all cores), same network, loss and
# optimizer. PyTorch comes from the venv pipeline/benches/dae.sh caches.
#   usage: pipeline/benches/fgd.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$root/pipeline/benches/torch_venv.sh"
cd "$root"
ours=$(cargo bench --quiet -p gesture-stages --bench fgd_step 2>/dev/null | grep '^{')
theirs=$("$venv/bin/python" pipeline/benches/fgd_torch.py 1 "$(nproc)")
python3 - "$ours" "$theirs" <<'PY'
import json, sys
ours = {r["window"]: r for r in map(json.loads, sys.argv[1].splitlines())}
ref = [json.loads(l) for l in sys.argv[2].splitlines()]
print("| system | window | step, batch 64 (ms) | burn / this |")
print("|---|---|---|---|")
for n, o in ours.items():
    print(f"| {o['system']} | {n} | {o['step_ms']:.1f} | |")
for r in ref:
    print(f"| {r['system']} | {r['window']} | {r['step_ms']:.1f} | {ours[r['window']]['step_ms'] / r['step_ms']:.2f}x |")
PY
