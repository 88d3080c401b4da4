#!/usr/bin/env bash
# Installs the build tree into a temporary prefix, then configures, builds and runs the consumer
# project against it: find_package(mskstab) and mskstab::mskstab work from an install.
# Usage: package_test.sh <build dir> <consumer source dir>
set -euo pipefail
build=$1
consumer=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
cmake --install "$build" --prefix "$tmp/prefix" >/dev/null
test -f "$tmp/prefix/lib/cmake/mskstab/mskstabConfig.cmake"
test -f "$tmp/prefix/include/mskstab/scenario/setup.hpp"
test -f "$tmp/prefix/share/mskstab/configs/paper.toml"
cmake -S "$consumer" -B "$tmp/build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH="$tmp/prefix" >/dev/null
cmake --build "$tmp/build" >/dev/null
MSKSTAB_CONFIG_DIR="$tmp/prefix/share/mskstab/configs" "$tmp/build/consumer"
