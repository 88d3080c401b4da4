#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, then configures, builds and runs the consumer
# project against it: find_package(mskstab) and mskstab::mskstab work from an install, without MPI
# (find_package(MPI) disabled) and without Boost: no installed header includes Boost or an internal
# header, none of the internal/ directories is installed, no installed header has a detail::
# namespace, the library holds no path of the source tree, every installed header compiles against
# the install alone (all_headers.cpp), and the consumer's binary does not load Open MPI. The
# install also holds the command line (bin/mskstab, drawing figures with the installed plots.py)
# and, when the build has it, the Python package (lib/python3.X/site-packages/mskstab), which
# imports from there and whose `python3 -m mskstab` runs the installed command line.
# Usage: package_test.sh <build dir> <consumer source dir> <source dir> [python]
set -euo pipefail
build=$1
consumer=$2
source=$3
python=${4:-}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
test -f "$tmp/prefix/lib/cmake/mskstab/mskstabConfig.cmake"
test -f "$tmp/prefix/include/mskstab/scenario/setup.hpp"
test -f "$tmp/prefix/share/mskstab/configs/paper.toml"
test -f "$tmp/prefix/share/doc/mskstab/docs/configuration.md"
test -x "$tmp/prefix/bin/mskstab"
env -u MSKSTAB_PLOT_DIR "$tmp/prefix/bin/mskstab" simulate --out "$tmp/run" >/dev/null
test -s "$tmp/run/position.png"
if [ -n "$python" ]; then
  site=$(dirname "$(find "$tmp/prefix/lib" -path '*-packages/mskstab/__init__.py' | head -1)")
  test -f "$site/_core"*.so && test -f "$site/plots.py" && test -f "$site/figure_style.py"
  (cd "$tmp" && PYTHONPATH=$(dirname "$site") MSKSTAB_CLI= "$python" - "$tmp" <<'PY' >/dev/null
import os, subprocess, sys
import mskstab
assert mskstab.__file__.startswith(sys.argv[1]), mskstab.__file__
run = mskstab.simulate(delay=0.2)
assert run.outcome.status == "settled", run.outcome
run.save(os.path.join(sys.argv[1], "py_run"), figures=True)
assert os.path.getsize(os.path.join(sys.argv[1], "py_run", "position.png")) > 0
import mskstab.__main__ as cli
assert cli.executable() == os.path.join(sys.argv[1], "prefix", "bin", "mskstab"), cli.executable()
out = subprocess.run([sys.executable, "-m", "mskstab", "config"], capture_output=True, text=True, check=True)
assert "delay = 0.3" in out.stdout
PY
  )
fi
inc="$tmp/prefix/include/mskstab"
if find "$inc" -name internal | grep .; then echo "FAIL: internal headers are installed" >&2; exit 1; fi
if grep -rlE '#include <boost/|"mskstab/([a-z_]+/)?internal/' "$inc"; then
  echo "FAIL: installed headers include Boost or internal headers" >&2; exit 1
fi
if grep -rlE 'namespace detail|detail::' "$inc"; then echo "FAIL: installed headers hold detail:: namespaces" >&2; exit 1; fi
if grep -qaF "$source/" "$tmp/prefix/lib/libmskstab.a"; then echo "FAIL: the library holds paths of $source" >&2; exit 1; fi
if grep -q -- "-ffp-contract\|-fno-math-errno\|-Wno-psabi\|-Werror" "$tmp/prefix/lib/cmake/mskstab/mskstabTargets.cmake"; then
  echo "FAIL: the exported target carries the project's private options" >&2; exit 1
fi
# Every installed header, included once, with the install's include directory and Eigen's only.
find "$inc" -name '*.hpp' | sort | sed "s|^$tmp/prefix/include/|#include \"|; s|\$|\"|" > "$tmp/all_headers.cpp"
count=$(wc -l < "$tmp/all_headers.cpp")
if [ "$count" -lt 40 ]; then echo "FAIL: only $count installed headers" >&2; exit 1; fi
c++ -std=c++20 -fsyntax-only -Wall -Wextra -Werror -I"$tmp/prefix/include" -isystem /usr/include/eigen3 "$tmp/all_headers.cpp"
cmake -S "$consumer" -B "$tmp/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$tmp/prefix" \
  -DCMAKE_DISABLE_FIND_PACKAGE_MPI=ON -DCMAKE_DISABLE_FIND_PACKAGE_Boost=ON >/dev/null
cmake --build "$tmp/build" >/dev/null
if ldd "$tmp/build/consumer" | grep -q libmpi; then echo "FAIL: the consumer loads Open MPI" >&2; exit 1; fi
"$tmp/build/consumer"
