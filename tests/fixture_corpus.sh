#!/usr/bin/env bash
# Lay out the shared fixtures as a GENEA 2020 corpus (Audio/, Motion/,
# Transcripts/) of symbolic links, for `make demo` until the project's own
# demo corpus (data/demo) exists. Nothing is copied.
#   usage: tests/fixture_corpus.sh FIXTURES_DIR OUT_DIR
set -euo pipefail
fx=$(cd "$1" && pwd)
out=$2
rm -rf "$out"
mkdir -p "$out/Audio" "$out/Motion" "$out/Transcripts"
link() { [ -e "$fx/$1" ] && ln -s "$fx/$1" "$out/$2"; return 0; }
# Real mocap with its speech (ZEGGS, 30 fps, no transcript).
link zeggs-067/067_Speech_2_x_1_0.wav Audio/Recording_001.wav
link zeggs-067/067_Speech_2_x_1_0.bvh Motion/Recording_001.bvh
# Trinity-style Google STT transcript and skeleton, with real 44.1 kHz Trinity speech
# (the transcript and motion belong to another talk: expect a duration warning and dropped sentences).
link trinity-audio/audio3_20sec.wav Audio/Recording_002.wav
link trinity-gesticulator/gesticulator_jeremy_howard_20fps.bvh Motion/Recording_002.bvh
link trinity-gesticulator/jeremy_howard.json Transcripts/Recording_002.json
# LibriVox utterances with pocketsphinx word times.
n=3
for f in "$fx"/librivox-pocketsphinx/*.wav; do
  [ -e "$f" ] || continue
  id=$(printf 'Recording_%03d' "$n")
  ln -s "$f" "$out/Audio/$id.wav"
  ln -s "${f%.wav}.json" "$out/Transcripts/$id.json"
  n=$((n + 1))
done
# TTS speech with a TSV (start end word) transcript.
link dsg-tts/tts.wav Audio/Recording_008.wav
link dsg-tts/tts_align_process.tsv Transcripts/Recording_008.tsv
# A Praat TextGrid transcript.
link praatio/mary.wav Audio/Recording_009.wav
link praatio/mary.TextGrid Transcripts/Recording_009.TextGrid
echo "fixture corpus: $(ls "$out/Audio" | wc -l) recordings in $out"
