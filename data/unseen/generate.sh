#!/usr/bin/env bash
# Regenerate the unseen-speaker check set (Audio/, Transcripts/, Alignments/)
# from texts.txt with Festival's kal_diphone voice, through the demo corpus's
# generator. Installs Festival and the voice when missing. Not run by
# `make test`: the generated files are committed.
set -euo pipefail
cd "$(dirname "$0")"
if ! command -v festival >/dev/null || [ ! -d /usr/share/festival/voices/english/kal_diphone ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq festival festvox-kallpc16k
fi
python3 ../demo/generate.py --voice kal_diphone --texts texts.txt --out .
