#!/usr/bin/env bash
# Benchmark and accuracy figures of the lexicon, align_model and align stages (issue 6):
#  1. accuracy on the demo corpus, trained from a flat start on its
#     transcripts only, scored against its exact Festival alignments;
#  2. the demo-trained model on an unseen voice and unseen texts (data/unseen);
#     with speaker adaptation (the default) and without (--no-adapt); and
#     where both references put fricative-vowel boundaries against the
#     acoustic onset (tests/boundary_landmarks.py);
#  3. the demo with silences spliced inside sentences, and with untranscribed
#     speech spliced in (tests/spliced_corpus.py): boundaries next to them;
#  4. the mismatch cut-off on real speech (needs the fixtures): transcript
#     costs of matched real utterances and of swapped transcripts, and of
#     ZEGGS's segments with pocketsphinx's transcript and with other words;
#  5. speed: training from a flat start and aligning one hour of speech made
#     of 11 copies of the demo corpus (62.7 min), beside a reference measured
#     in the same run: the audio_features stage over the same hour (one pass
#     of MFCC + F0 over every sample, the floor for any aligner).
#   usage: pipeline/benches/align.sh [FIXTURES]
set -euo pipefail
root=$(cd "$(dirname "$0")/../.." && pwd)
fixtures=${1:-${GESTURE_FIXTURES:-$root/../shared/fixtures}}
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

model="$work/demo-build/align_model/acoustic_model"
# align_folder CORPUS OUT [FLAGS...]: gesture align every Audio/*.wav with its Transcripts/*.json.
align_folder() {
  local corpus=$1 out=$2; shift 2
  mkdir -p "$out"
  for wav in "$corpus"/Audio/*.wav; do
    n=$(basename "$wav" .wav)
    "$gesture" align "$wav" "$corpus/Transcripts/$n.json" -o "$out/$n.TextGrid" --model "$model" "$@" 2>/dev/null &
  done
  wait
}
for mode in adapted plain; do
  flags=(); [ "$mode" = plain ] && flags=(--no-adapt)
  echo "== unseen voice (kal_diphone) and texts, with the demo-trained model, $mode"
  align_folder "$root/data/unseen" "$work/unseen-$mode" "${flags[@]}"
  "$gesture" align-eval --textgrids "$work/unseen-$mode" --reference "$root/data/unseen/Alignments"
done

# The references' labelling convention, against a landmark that needs no
# labels (tests/boundary_landmarks.py; numpy from the voicing bench's venv).
source "$root/pipeline/benches/praat_venv.sh"
echo "== fricative-vowel boundaries against the low-band energy onset"
align_folder "$root/data/demo" "$work/demo-hyp"
"$venv/bin/python" "$root/tests/boundary_landmarks.py" demo "$root/data/demo/Audio" "$root/data/demo/Alignments" "$work/demo-hyp"
"$venv/bin/python" "$root/tests/boundary_landmarks.py" unseen "$root/data/unseen/Audio" "$root/data/unseen/Alignments" "$work/unseen-adapted"

for mode in pauses fillers; do
  echo "== demo with $mode spliced in (tests/spliced_corpus.py $mode), demo-trained model"
  python3 "$root/tests/spliced_corpus.py" "$mode" "$root/data/demo" "$work/$mode" 2>/dev/null
  align_folder "$work/$mode" "$work/$mode-hyp"
  python3 "$root/tests/spliced_corpus.py" score "$work/$mode" "$work/$mode-hyp"
  "$gesture" align-eval --textgrids "$work/$mode-hyp" --reference "$work/$mode/Alignments" | tail -2
done

echo "== mismatch cut-off on real speech (transcript cost, nats per frame)"
if [ -d "$fixtures/librivox-pocketsphinx" ]; then
  cal="$work/cal"
  mkdir -p "$cal"
  for wav in "$root"/data/demo/Audio/*.wav; do
    n=$(basename "$wav" .wav)
    ln -s "$wav" "$cal/$n.wav"; ln -s "$root/data/demo/Transcripts/$n.json" "$cal/$n.json"
  done
  lv="$fixtures/librivox-pocketsphinx/sense_and_sensibility_01_austen_64kb"
  stems="0870 0880 0890 0920 0930"
  for u in $stems; do ln -s "$lv-$u.wav" "$cal/lv-$u.wav"; ln -s "$lv-$u.txt" "$cal/lv-$u.txt"; done
  ln -s "$fixtures/praatio/bobby.wav" "$cal/bobby.wav"; ln -s "$fixtures/praatio/bobby_words.TextGrid" "$cal/bobby.TextGrid"
  ln -s "$fixtures/praatio/mary.wav" "$cal/mary.wav"; ln -s "$fixtures/praatio/mary.TextGrid" "$cal/mary.TextGrid"
  ln -s "$fixtures/dsg-tts/tts.wav" "$cal/tts.wav"; ln -s "$fixtures/dsg-tts/tts.txt" "$cal/tts.txt"
  "$gesture" run --data "$cal" --build "$work/cal-build" --until align_model >/dev/null 2>&1
  costs() {
    "$gesture" align "$1" "$2" -o "$work/cal.TextGrid" --model "$work/cal-build/align_model/acoustic_model" --scores 2>&1 \
      | sed -n 's/.*transcript_cost \([0-9.]*\).*/\1/p'
  }
  cost() { costs "$@" | head -1; }
  matched=""; for u in $stems; do matched+=" $(cost "$cal/lv-$u.wav" "$cal/lv-$u.txt")"; done
  matched+=" $(cost "$cal/bobby.wav" "$cal/bobby.TextGrid") $(cost "$cal/mary.wav" "$cal/mary.TextGrid") $(cost "$cal/tts.wav" "$cal/tts.txt")"
  demo=$(for wav in "$root"/data/demo/Audio/*.wav; do costs "$wav" "$root/data/demo/Transcripts/$(basename "$wav" .wav).json"; done | sort -n | tail -1)
  set -- $stems
  swapped=""; for u in $stems; do v=$(echo $stems | tr ' ' '\n' | grep -A1 "^$u$" | tail -1); [ "$v" = "$u" ] && v=$1; swapped+=" $(cost "$cal/lv-$u.wav" "$cal/lv-$v.txt")"; done
  echo "model trained on the demo + the real utterances (MFA's way)"
  echo "matched real speech (5 LibriVox, praatio bobby and mary, a TTS clip):$matched"
  echo "demo transcript segments, highest: $demo"
  echo "LibriVox audio with the next utterance's text:$swapped"
  echo "cut-off: align.max_transcript_cost = $(sed -n 's/^max_transcript_cost = //p' "$root/data/gesture.toml")"

  # ZEGGS: spontaneous, expressive, no transcript; pocketsphinx's (uncorrected)
  # and its twin with other words at the same times (tests/asr_transcript.py).
  psvenv=$HOME/.cache/gesture-bench/pocketsphinx-venv
  [ -x "$psvenv/bin/python" ] || { python3 -m venv "$psvenv" &&
    "$psvenv/bin/pip" install --quiet --disable-pip-version-check pocketsphinx==5.1.1; }
  zg="$work/zeggs"
  mkdir -p "$zg/Audio" "$zg/Transcripts"
  "$psvenv/bin/python" "$root/tests/asr_transcript.py" "$fixtures/zeggs-067/067_Speech_2_x_1_0.wav" \
    "$root/data/demo/texts.txt" "$work/zeggs-asr" >/dev/null
  for wav in "$root"/data/demo/Audio/*.wav; do
    n=$(basename "$wav" .wav)
    ln -s "$wav" "$zg/Audio/$n.wav"; ln -s "$root/data/demo/Transcripts/$n.json" "$zg/Transcripts/$n.json"
  done
  ln -s "$fixtures/zeggs-067/067_Speech_2_x_1_0.wav" "$zg/Audio/zeggs.wav"
  cp "$work/zeggs-asr/067_Speech_2_x_1_0.json" "$zg/Transcripts/zeggs.json"
  "$gesture" run --data "$zg" --build "$work/zeggs-build" --until align_model >/dev/null 2>&1
  zcosts() {
    "$gesture" align "$fixtures/zeggs-067/067_Speech_2_x_1_0.wav" "$1" -o "$work/zeggs.TextGrid" \
      --model "$work/zeggs-build/align_model/acoustic_model" --scores 2>&1 \
      | sed -n 's/.*transcript_cost \([0-9.]*\).*/\1/p' | tr '\n' ' '
  }
  echo "model trained on the demo + ZEGGS with pocketsphinx's transcript"
  echo "ZEGGS segments, pocketsphinx's words: $(zcosts "$work/zeggs-asr/067_Speech_2_x_1_0.json")"
  echo "ZEGGS segments, other words at the same times: $(zcosts "$work/zeggs-asr/067_Speech_2_x_1_0_other_words.json")"
else
  echo "SKIPPED: no fixtures at $fixtures"
fi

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
