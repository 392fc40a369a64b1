#!/usr/bin/env bash
# Speed of `gesture evaluate` (every measure but the FGD encoder's training)
# on one hour of motion for 3 systems: 53 copies of the ZEGGS fixture's BVH
# (68.8 s at 30 fps, 75 joints; 60.8 min) as natural motion, and as each of
# three systems the same motion with its first 7, 13 or 29 frames dropped
# (distinct windows: no system equals the reference). Target: <= 10 s on 2
# cores. Timed three times: without the FGD; with it and the plots, for
# encoders of 30- and of 60-frame windows (GENEA's default; more raw values
# per window than windows, the Gram route) trained on the demo corpus first,
# untimed.
#   usage: pipeline/benches/evaluate.sh FIXTURES_DIR
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=${KEEP_WORK:-$(mktemp -d)}
trap '[ -n "${KEEP_WORK:-}" ] || rm -rf "$work"' EXIT
bvh="$fx/zeggs-067/067_Speech_2_x_1_0.bvh"
drop() { # drop the first $1 frames of $bvh
  python3 - "$bvh" "$1" <<'PY'
import sys
text = open(sys.argv[1]).read()
head, motion = text.split("MOTION\n", 1)
lines = motion.splitlines(keepends=True)
frames = lines[2:][int(sys.argv[2]):]
sys.stdout.write(head + "MOTION\n" + f"Frames: {len(frames)}\n" + lines[1] + "".join(frames))
PY
}
mkdir -p "$work/natural" "$work/src"
cp "$bvh" "$work/src/natural.bvh"
for system in a:7 b:13 c:29; do drop "${system#*:}" > "$work/src/${system%%:*}.bvh"; done
for system in natural a b c; do
  mkdir -p "$work/$system"
  for i in $(seq -f '%03g' 1 53); do
    ln -s "$work/src/$system.bvh" "$work/$system/Recording_$i.bvh"
  done
done
"$gesture" demo-motion "$root/data/demo" > /dev/null
"$gesture" run --data "$root/data/demo" --build "$work/demo" --until fgd_model > /dev/null 2>&1
cp -r "$root/data/demo" "$work/demo60"
sed -i 's/^window = 30/window = 60/' "$work/demo60/corpus.toml"
"$gesture" run --data "$work/demo60" --build "$work/build60" --until fgd_model > /dev/null 2>&1
timed() {
  local what=$1; shift
  local start end
  start=$(date +%s.%N)
  "$gesture" evaluate --reference "$work/natural" --system "a=$work/a" --system "b=$work/b" \
    --system "c=$work/c" -o "$work/report" "$@" > /dev/null
  end=$(date +%s.%N)
  python3 -c "print(f'gesture evaluate, 60.8 min x (natural + 3 systems), $what: {$end - $start:.2f} s')"
}
timed "no FGD, no plots" --no-plots
timed "with the FGD (30-frame windows) and the plots" --fgd-encoder "$work/demo/fgd_model/fgd"
timed "with the FGD (60-frame windows) and the plots" --fgd-encoder "$work/build60/fgd_model/fgd"
grep -A6 '^| system' "$work/report/report.md"
