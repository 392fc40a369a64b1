#!/usr/bin/env bash
# Speed of the evaluation with its intervals: one hour of motion x 4
# systems, B = 1000 bootstrap draws (issue 34's target: <= 30 s on 2 cores).
# - BVH with speech: 53 copies of the ZEGGS take (68.8 s, 60.8 min) as
#   natural motion, each system the same take with its first 7, 13, 29 or
#   41 frames dropped, its WAV beside each copy: every measure, BC, the beat
#   score and the mismatch test (2,756 pairs), FGD aside.
# - SMPL-X rotations: 57 copies of the BEAT2 take (63.5 s, 60.3 min), the
#   systems its poses with 7, 13, 29 or 41 frames dropped, no body model: the
#   Leaderboard's FD_g / FD_k / var_k on 165 values per frame (the largest
#   covariances, one 165 x 165 eigenproblem per system per draw).
#   usage: pipeline/benches/evaluate_intervals.sh FIXTURES_DIR
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=${KEEP_WORK:-$(mktemp -d)}
trap '[ -n "${KEEP_WORK:-}" ] || rm -rf "$work"' EXIT
py="$root/.venv/bin/python"
bvh="$fx/zeggs-067/067_Speech_2_x_1_0.bvh"
mkdir -p "$work/src" "$work/audio"
"$py" - "$bvh" "$fx/beat2-take/2_scott_0_1_1.npz" "$work/src" <<'PY'
import sys, numpy as np
bvh, npz, out = sys.argv[1:]
text = open(bvh).read()
head, motion = text.split("MOTION\n", 1)
lines = motion.splitlines(keepends=True)
z = dict(np.load(npz, allow_pickle=True))
n = z["poses"].shape[0]
for name, drop in [("natural", 0), ("a", 7), ("b", 13), ("c", 29), ("d", 41)]:
    frames = lines[2:][drop:]
    open(f"{out}/{name}.bvh", "w").write(head + "MOTION\n" + f"Frames: {len(frames)}\n" + lines[1] + "".join(frames))
    cut = {k: (v[drop:] if getattr(v, "ndim", 0) >= 1 and v.shape[0] == n else v) for k, v in z.items()}
    np.savez(f"{out}/{name}.npz", **cut)
PY
for system in natural a b c d; do
  mkdir -p "$work/bvh/$system" "$work/npz/$system"
  for i in $(seq -f '%03g' 1 57); do
    [ "$i" -le 53 ] && ln -s "$work/src/$system.bvh" "$work/bvh/$system/take_$i.bvh"
    ln -s "$work/src/$system.npz" "$work/npz/$system/take_$i.npz"
  done
done
for i in $(seq -f '%03g' 1 53); do ln -s "$fx/zeggs-067/067_Speech_2_x_1_0.wav" "$work/audio/take_$i.wav"; done
timed() {
  local what=$1 kind=$2; shift 2
  local start end
  start=$(date +%s.%N)
  "$gesture" evaluate --reference "$work/$kind/natural" --system "a=$work/$kind/a" \
    --system "b=$work/$kind/b" --system "c=$work/$kind/c" --system "d=$work/$kind/d" \
    --no-plots --replicates 1000 -o "$work/report-$kind" "$@" > /dev/null
  end=$(date +%s.%N)
  python3 -c "print(f'gesture evaluate, 1 h x (natural + 4 systems), B = 1000, $what: {$end - $start:.2f} s')"
}
timed "BVH with speech (every measure but the FGD)" bvh --audio "$work/audio"
timed "SMPL-X rotations, 165 values per frame" npz
