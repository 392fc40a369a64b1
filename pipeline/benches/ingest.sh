#!/usr/bin/env bash
# Benchmark of the dataset build so far (ingest + segment): one hour of real
# speech and mocap, made of links to the ZEGGS fixture (68.8 s of 16 kHz audio
# + 30 fps BVH, with a generated transcript), measured cold (every shard made)
# and warm (nothing to do), beside a reference measured in the same run:
# reading every input byte once (`cat > /dev/null`), the floor for any tool
# that checks its inputs.
#   usage: pipeline/benches/ingest.sh FIXTURES_DIR
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
corpus="$work/corpus"
mkdir -p "$corpus/Audio" "$corpus/Motion" "$corpus/Transcripts"
copies=53   # 53 x 68.8 s = 60.8 min
words=$(python3 - <<'PY'
import json
ws, t, k = [], 0.2, 0
while t < 68.0:
    k += 1
    w = "word." if k % 9 == 0 else "word"
    ws.append({"start_time": f"{t:.1f}s", "end_time": f"{t + 0.3:.1f}s", "word": w})
    t += 0.4
print(json.dumps([{"alternatives": [{"transcript": "", "words": ws}]}]))
PY
)
for i in $(seq -f '%03g' 1 $copies); do
  cp "$fx/zeggs-067/067_Speech_2_x_1_0.wav" "$corpus/Audio/Recording_$i.wav"
  cp "$fx/zeggs-067/067_Speech_2_x_1_0.bvh" "$corpus/Motion/Recording_$i.bvh"
  echo "$words" > "$corpus/Transcripts/Recording_$i.json"
done
python3 - "$gesture" "$corpus" "$work" "$copies" <<'PY'
import glob, os, subprocess, sys, time
gesture, corpus, work, copies = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4])
files = sorted(glob.glob(os.path.join(corpus, "*", "*")))
def timed(fn):
    t = time.perf_counter(); fn(); return time.perf_counter() - t
def read_all():
    for f in files:
        with open(f, "rb") as fh:
            while fh.read(1 << 20):
                pass
def run(build, threads):
    env = dict(os.environ, RAYON_NUM_THREADS=str(threads))
    subprocess.run([gesture, "run", "--data", corpus, "--build", build], env=env, check=True, capture_output=True)
read_all()  # warm the page cache, as for every measurement below
ref = timed(read_all)
cold2 = timed(lambda: run(os.path.join(work, "b2"), 2))
warm = timed(lambda: run(os.path.join(work, "b2"), 2))
cold1 = timed(lambda: run(os.path.join(work, "b1"), 1))
hours = copies * 68.8333 / 3600
size = sum(os.path.getsize(f) for f in files) / 1e6
print(f"corpus: {copies} recordings, {hours * 60:.1f} min of audio + 30 fps mocap, {size:.0f} MB")
print(f"{'reference: read every input byte (Python)':<46} {ref:8.3f} s")
print(f"{'gesture run, cold, 2 threads':<46} {cold2:8.3f} s  ({cold2 / ref:.1f}x the reference)")
print(f"{'gesture run, cold, 1 thread':<46} {cold1:8.3f} s  ({cold1 / cold2:.2f}x the 2-thread time)")
print(f"{'gesture run, nothing to do':<46} {warm:8.3f} s")
print(f"{'cold throughput, 2 threads':<46} {hours / cold2:8.2f} h of audio per second")
PY
