#!/usr/bin/env bash
# `pip install --no-build-isolation .` into a fresh virtual environment (with Debian's packages
# visible), offline, reusing the configured build directory: the package imports from the venv,
# runs a simulation, and its `mskstab` entry point and `python -m mskstab` run the command line
# that the wheel carries (mskstab/bin/mskstab).
# Usage: pip_test.sh <python> <build dir> <source dir>
set -euo pipefail
python=$1
build=$(cd "$2" && pwd)
source=$3
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$python" -m venv --system-site-packages "$tmp/venv"
# The source tree is copied (setuptools writes its build/ and egg-info beside the sources).
mkdir "$tmp/src"
(cd "$source" && git ls-files -z --cached --others --exclude-standard 2>/dev/null | xargs -0 cp --parents -t "$tmp/src" 2>/dev/null) ||
  cp -r "$source/." "$tmp/src"
MSKSTAB_CMAKE_BUILD_DIR="$build" "$tmp/venv/bin/pip" install --no-build-isolation --no-index --quiet "$tmp/src"
cd "$tmp"
"$tmp/venv/bin/python" - "$tmp" <<'PY'
import os, subprocess, sys
import mskstab
site = os.path.dirname(mskstab.__file__)
assert site.startswith(os.path.join(sys.argv[1], "venv")), site
run = mskstab.simulate(delay=0.2)
assert run.outcome.status == "settled", run.outcome
import mskstab.__main__ as cli
assert cli.executable() == os.path.join(site, "bin", "mskstab"), cli.executable()
out = subprocess.run([sys.executable, "-m", "mskstab", "config"], capture_output=True, text=True, check=True)
assert "delay = 0.3" in out.stdout
out = subprocess.run([os.path.join(sys.argv[1], "venv", "bin", "mskstab"), "config", "--set", "controller.delay=0.2"],
                     capture_output=True, text=True, check=True)
assert "delay = 0.2" in out.stdout
print(f"pip install: mskstab {mskstab.__version__} in {site}, {run.outcome}")
PY
