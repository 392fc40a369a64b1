# Sourced by the bench scripts: $venv, a venv cached outside the repo with
# parselmouth (Praat), numpy, scipy and pyarrow, made when missing.
venv=$HOME/.cache/gesture-bench/praat-venv
[ -x "$venv/bin/python" ] || { python3 -m venv "$venv" &&
  "$venv/bin/pip" install --quiet --disable-pip-version-check praat-parselmouth==0.4.6 numpy scipy pyarrow==26.0.1; }
