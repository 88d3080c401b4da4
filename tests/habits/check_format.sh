#!/usr/bin/env bash
# Fails when a C++ source of the project differs from its clang-format (.clang-format): every file
# tracked by git (or, outside a clone, found) under src, apps, tests, bench and python.
# Usage: check_format.sh <clang-format> <source dir>
set -euo pipefail
cf=$1
root=$2
if ! command -v "$cf" >/dev/null 2>&1; then
  echo "error: $cf not found; scripts/install-deps.sh installs clang-format" >&2
  exit 1
fi
cd "$root"
if [ -d .git ] || git rev-parse --git-dir >/dev/null 2>&1; then
  mapfile -t files < <(git ls-files -- '*.cpp' '*.hpp')
else
  mapfile -t files < <(find src apps tests bench python -name '*.cpp' -o -name '*.hpp' | sort)
fi
bad=()
for f in "${files[@]}"; do
  "$cf" --dry-run --Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
echo "clang-format ($("$cf" --version | grep -o 'version [0-9.]*')): ${#files[@]} files, ${#bad[@]} differ"
if [ ${#bad[@]} -gt 0 ]; then
  printf '  %s\n' "${bad[@]}"
  echo "reformat with: $cf -i ${bad[*]}"
  exit 1
fi
