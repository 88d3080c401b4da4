#!/usr/bin/env bash
# Strong scaling of the sweeps on this machine (issue 13): one thread, 2 threads, 2 MPI processes of
# one thread, on a convergence map (the uniform 5 mm basin map, 36,980 runs) and a stability chart
# (61 x 61 certified root computations per panel). Each configuration is run REPEAT times; prints
# the wall times (best, worst), the speed-up against one thread and the parallel efficiency, and
# checks that every run wrote the same files (compare_outputs.py).
#
#   scripts/mpi_scaling.sh [BUILD_DIR] [REPEAT]      (defaults: build/release 2)
set -eu
build=${1:-build/release}; repeat=${2:-2}
bin="$build/apps/mskstab"
src=$(cd "$(dirname "$0")/.." && pwd)
py=${MSKSTAB_PYTHON:-/usr/bin/python3}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
mpirun=(mpirun --allow-run-as-root --oversubscribe --quiet)

cases=(
  "basin_5mm|basin --no-figures --set basin.delay_points=0 --set basin.grid_spacing=0.005 --set basin.min_spacing=0.005"
  "chart_61|chart --no-figures --set analysis.chart_points=61"
)
now() { date +%s.%N; }
for c in "${cases[@]}"; do
  name=${c%%|*}; args=${c#*|}
  declare -A best=() worst=()
  for r in $(seq "$repeat"); do
    for mode in threads1 threads2 np2; do
      out="$tmp/$name.$mode"
      t0=$(now)
      case $mode in
        threads1) $bin $args --threads 1 --out "$out" >/dev/null 2>&1 ;;
        threads2) $bin $args --threads 2 --out "$out" >/dev/null 2>&1 ;;
        np2) "${mpirun[@]}" -np 2 $bin $args --threads 1 --out "$out" >/dev/null 2>"$tmp/err"
             grep -h "parallel efficiency" "$tmp/err" | sed 's/^/    /' | sort | uniq -c | sort -rn | head -3 >"$tmp/$name.eff" ;;
      esac
      t=$(awk -v a="$(now)" -v b="$t0" 'BEGIN { print a - b }')
      best[$mode]=$(awk -v t="$t" -v b="${best[$mode]:-1e9}" 'BEGIN { print (t < b) ? t : b }')
      worst[$mode]=$(awk -v t="$t" -v w="${worst[$mode]:-0}" 'BEGIN { print (t > w) ? t : w }')
    done
  done
  "$py" "$src/scripts/compare_outputs.py" "$tmp/$name.threads1" "$tmp/$name.threads2" >/dev/null &&
    "$py" "$src/scripts/compare_outputs.py" "$tmp/$name.threads1" "$tmp/$name.np2" >/dev/null &&
    same="same files" || same="FILES DIFFER"
  echo "$name ($repeat runs each, $same; load $(cut -d' ' -f1 /proc/loadavg)):"
  for mode in threads1 threads2 np2; do
    awk -v m="$mode" -v b="${best[$mode]}" -v w="${worst[$mode]}" -v one="${best[threads1]}" -v p="$([ $mode = threads1 ] && echo 1 || echo 2)" \
      'BEGIN { printf "  %-9s best %6.2f s  worst %6.2f s  speed-up %.2f  efficiency %3.0f %%\n", m, b, w, one / b, 100 * one / b / p }'
  done
  echo "  the sweeps' own efficiency under -np 2 (process 0's lines, most frequent first):"
  cat "$tmp/$name.eff"
done
