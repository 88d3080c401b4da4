#!/usr/bin/env bash
# Executes the notebooks with Debian's jupyter-nbconvert (kernel python3 = /usr/bin/python3) and the
# built module, writing the executed copies, outputs included, into <out dir>.
# Usage: scripts/run_notebooks.sh <module dir, e.g. build/release/python> <out dir> [notebook.ipynb ...]
# MSKSTAB_NOTEBOOK_QUICK=1 makes the notebooks use coarse grids and small budgets.
set -euo pipefail
pydir=$(cd "$1" && pwd)
out=$2
shift 2
src="$(cd "$(dirname "$0")/.." && pwd)/notebooks"
notebooks=("$@")
[ ${#notebooks[@]} -gt 0 ] || notebooks=("$src"/*.ipynb)
mkdir -p "$out"
for nb in "${notebooks[@]}"; do
  start=$(date +%s%N)
  PYDEVD_DISABLE_FILE_VALIDATION=1 PYTHONPATH="$pydir${PYTHONPATH:+:$PYTHONPATH}" /usr/bin/jupyter-nbconvert --log-level=WARN --to notebook --execute \
    --ExecutePreprocessor.timeout=900 --ExecutePreprocessor.kernel_name=python3 --output-dir "$out" "$nb"
  echo "$(basename "$nb"): executed in $(( ($(date +%s%N) - start) / 1000000 )) ms -> $out"
done
