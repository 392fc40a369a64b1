#!/usr/bin/env bash
# Voicing and F0 against Praat (issue 18): our YIN tracker beside Praat's
# autocorrelation tracker (parselmouth to_pitch_ac, 75-500 Hz, default
# thresholds) on every real-speech fixture, frame by frame at 100 fps
# (tests/voicing_praat.py), with the default settings and with the ones
# before issue 18 (one 0.2 threshold for the period and the voicing, no
# relative silence floor). parselmouth goes into a venv cached outside the
# repo (~/.cache/gesture-bench/praat-venv).
#   usage: pipeline/benches/voicing.sh [FIXTURES_DIR]
set -euo pipefail
fx=$(cd "${1:-../shared/fixtures}" && pwd)
root=$(cd "$(dirname "$0")/../.." && pwd)
source "$root/pipeline/benches/praat_venv.sh"
wavs=("$fx/trinity-audio/audio3_20sec.wav" "$fx/zeggs-067/067_Speech_2_x_1_0.wav" "$fx"/librivox-pocketsphinx/*.wav)
before=$(mktemp --suffix=.toml)
trap 'rm -f "$before"' EXIT
printf '[audio_features]\nvoicing_threshold = 0.2\nsilence_relative = 0.0\n' > "$before"
for setting in default before; do
  config=-; [ $setting = before ] && config=$before
  echo "settings: $setting"
  "$venv/bin/python" "$root/tests/voicing_praat.py" "$root/target/release/gesture" "$config" "${wavs[@]}" | python3 -c '
import json, sys
cols = ["praat_voiced", "ours_voiced", "agreement", "praat_only", "ours_only", "median_f0_error", "gross_f0_errors"]
print("| file | frames | Praat voiced | ours voiced | agreement | Praat only | ours only | median F0 error | gross F0 errors |")
print("|---|---|---|---|---|---|---|---|---|")
for line in sys.stdin:
    d = json.loads(line)
    cells = ["{:.1%}".format(d[c]) if c in cols[:5] else "{:.2%}".format(d[c]) for c in cols]
    print("| " + " | ".join([d["file"], str(d["frames"])] + cells) + " |")'
done
