#!/usr/bin/env bash
# Benchmark and accuracy figures of the lexicon, align_model and align stages (issue 6):
#  1. accuracy on the demo corpus, trained from a flat start on its
#     transcripts only, scored against its exact Festival alignments;
#  2. the demo-trained model on an unseen voice and unseen texts (data/unseen);
#  3. speed: training from a flat start and aligning one hour of speech made
#     of 11 copies of the demo corpus (62.7 min), beside a reference measured
#     in the same run: the audio_features stage over the same hour (one pass
#     of MFCC + F0 over every sample, the floor for any aligner).
#   usage: pipeline/benches/align.sh
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
gesture="$root/target/release/gesture"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

demo="$work/demo"
mkdir -p "$demo"
ln -s "$root/data/demo/Audio" "$demo/Audio"
ln -s "$root/data/demo/Transcripts" "$demo/Transcripts"
"$gesture" run --data "$demo" --build "$work/demo-build" --until align 2>/dev/null
echo "== demo corpus (5.7 min), flat start, against data/demo/Alignments"
"$gesture" align-eval --build "$work/demo-build" --reference "$root/data/demo/Alignments"

echo "== unseen voice (kal_diphone) and texts, with the demo-trained model"
mkdir -p "$work/unseen"
for wav in "$root"/data/unseen/Audio/*.wav; do
  n=$(basename "$wav" .wav)
  "$gesture" align "$wav" "$root/data/unseen/Transcripts/$n.json" -o "$work/unseen/$n.TextGrid" \
    --model "$work/demo-build/align_model/acoustic_model" 2>/dev/null
done
"$gesture" align-eval --textgrids "$work/unseen" --reference "$root/data/unseen/Alignments"

hour="$work/hour"
mkdir -p "$hour/Audio" "$hour/Transcripts"
for k in $(seq -f '%02g' 1 11); do
  for wav in "$root"/data/demo/Audio/*.wav; do
    n=$(basename "$wav" .wav)
    ln -s "$wav" "$hour/Audio/${n}_$k.wav"
    ln -s "$root/data/demo/Transcripts/$n.json" "$hour/Transcripts/${n}_$k.json"
  done
done
for stage in ingest segment lexicon; do
  "$gesture" run --data "$hour" --build "$work/hour-build" --only "$stage" >/dev/null 2>&1
done
python3 - "$gesture" "$hour" "$work/hour-build" <<'PY'
import subprocess, sys, time
gesture, data, build = sys.argv[1:]
def timed(stage):
    t = time.perf_counter()
    subprocess.run([gesture, "run", "--data", data, "--build", build, "--only", stage],
                   check=True, capture_output=True)
    return time.perf_counter() - t
minutes = 11 * 5.7
ref = timed("audio_features")
fit = timed("align_model")
apply = timed("align")
align = fit + apply
print(f"== one hour of speech ({minutes:.1f} min of audio, 935 sentences), 2 threads")
print(f"reference: audio_features stage over the same audio  {ref:7.1f} s")
print(f"align_model: features, flat-start training           {fit:7.1f} s")
print(f"align: features, alignment                           {apply:7.1f} s")
print(f"align_model + align                                  {align:7.1f} s"
      f" = {align / (minutes / 60):.0f} s per hour of audio ({align / ref:.1f}x the reference)")
PY
