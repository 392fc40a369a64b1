#!/usr/bin/env bash
# Speed of `gesture evaluate` (every measure but the FGD encoder's training)
# on one hour of motion for 3 systems: 53 links to the ZEGGS fixture's BVH
# (68.8 s at 30 fps, 75 joints; 60.8 min) as natural motion and as each of
# three systems. Target: <= 10 s on 2 cores.
#   usage: pipeline/benches/evaluate.sh FIXTURES_DIR
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for system in natural a b c; do
  mkdir -p "$work/$system"
  for i in $(seq -f '%03g' 1 53); do
    ln -s "$fx/zeggs-067/067_Speech_2_x_1_0.bvh" "$work/$system/Recording_$i.bvh"
  done
done
start=$(date +%s.%N)
"$gesture" evaluate --reference "$work/natural" --system "a=$work/a" --system "b=$work/b" \
  --system "c=$work/c" -o "$work/report" > /dev/null
end=$(date +%s.%N)
python3 -c "print(f'gesture evaluate, 60.8 min x (natural + 3 systems): {$end - $start:.2f} s')"
