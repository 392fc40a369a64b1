# Sourced by the PyTorch comparisons (dae.sh, fgd.sh): sets $venv to a venv
# with PyTorch 2.9.1, cached outside the repo (~/.cache/gesture-bench),
# creating it on first use.
venv="${GESTURE_BENCH_CACHE:-$HOME/.cache/gesture-bench}/torch-venv"
if ! "$venv/bin/python" -c "import torch" 2>/dev/null; then
  python3 -m venv "$venv"
  "$venv/bin/pip" install --quiet --disable-pip-version-check torch==2.9.1 numpy
fi
