#!/usr/bin/env bash
# Runs clang-tidy (.clang-tidy: a small set of checks, warnings as errors) over the library's and the
# command line's sources, with the build's compile_commands.json. Fails on any finding.
# Usage: check_tidy.sh <run-clang-tidy> <clang-tidy> <build dir> <source dir>
set -euo pipefail
runner=$1
tidy=$2
build=$3
root=$4
for p in "$runner" "$tidy"; do
  if ! command -v "$p" >/dev/null 2>&1; then
    echo "error: $p not found; scripts/install-deps.sh installs clang-tidy" >&2
    exit 1
  fi
done
log=$(mktemp)
trap 'rm -f "$log"' EXIT
# GCC's own warning options in the compile commands are unknown to clang.
if "$runner" -quiet -clang-tidy-binary "$tidy" -p "$build" -j "$(nproc)" \
     -extra-arg=-Wno-unknown-warning-option "$root/src/mskstab/.*\.cpp|$root/apps/.*\.cpp" >"$log" 2>&1; then
  status=0
else
  status=1
fi
sed -i "s/\x1b\\[[0-9;]*m//g" "$log"  # no colours
findings=$(grep -cE '(warning|error): .*\[[a-z-]+(,[a-z-]+)*\]$' "$log" || true)
files=$(grep -c '^clang-tidy' "$log" || true)
echo "clang-tidy ($("$tidy" --version | grep -o 'version [0-9.]*')): $files files, $findings findings"
if [ "$status" -ne 0 ] || [ "$findings" -ne 0 ]; then
  grep -E '(warning|error): ' "$log" | sort -u | head -50
  exit 1
fi
