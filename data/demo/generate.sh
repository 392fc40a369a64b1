#!/usr/bin/env bash
# Regenerate the demo corpus (Audio/, Transcripts/, Alignments/) from texts.txt.
# Installs Festival and the voices when missing (Debian packages). Not run by
# `make test`: the generated files are committed.
set -euo pipefail
cd "$(dirname "$0")"
if ! command -v festival >/dev/null || [ ! -d /usr/share/festival/voices/us/cmu_us_slt_arctic_hts ]; then
  apt-get update -qq
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq festival festvox-us-slt-hts festvox-kallpc16k
fi
python3 generate.py
