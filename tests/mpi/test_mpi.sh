#!/usr/bin/env bash
# Sweeps shared between MPI processes (issue 13): mpirun -np 2 and -np 3 give the same files as one
# process with threads (CSV byte for byte, JSON value for value but for the wall-clock timings);
# bad input is refused once, with exit 2 and nothing written; a failing process fails the job with
# its rank named and leaves no result; a killed or stopped run resumes to the same files.
set -u
bin="$1"; src="$2"; mpirun="$3"
py=${MSKSTAB_PYTHON:-/usr/bin/python3}
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
run_mpi() { "$mpirun" --allow-run-as-root --oversubscribe --quiet "$@"; }

same() {  # same DIR_A DIR_B: identical CSV bytes and file lists, JSON equal but for timings
  local a="$1" b="$2"
  if ! diff <(cd "$a" && find . -type f | sort) <(cd "$b" && find . -type f | sort) >/dev/null; then
    echo "FAIL: $a and $b hold different files"; fail=1; return
  fi
  for f in $(cd "$a" && find . -name '*.csv'); do
    cmp -s "$a/$f" "$b/$f" || { echo "FAIL: $b/$f differs from $a/$f"; fail=1; }
  done
  "$py" "$src/scripts/compare_outputs.py" "$a" "$b" >"$tmp/compare" ||
    { echo "FAIL: $a vs $b:"; cat "$tmp/compare"; fail=1; }
}

check() {  # check NAME COMMAND ARGS...: threads vs 2 and 3 processes
  local name="$1"; shift
  "$bin" "$@" --no-figures --threads 2 --out "$tmp/$name.threads" >/dev/null 2>"$tmp/stderr" ||
    { echo "FAIL: $name with threads"; cat "$tmp/stderr"; fail=1; return; }
  for np in 2 3; do
    run_mpi -np $np "$bin" "$@" --no-figures --threads 1 --out "$tmp/$name.np$np" >"$tmp/stdout" 2>"$tmp/stderr" ||
      { echo "FAIL: $name with -np $np"; cat "$tmp/stderr"; fail=1; continue; }
    grep -q "$np processes" "$tmp/stderr" || { echo "FAIL: $name -np $np did not share its sweeps"; cat "$tmp/stderr"; fail=1; }
    [ "$(grep -c wrote "$tmp/stdout")" -eq 1 ] || { echo "FAIL: $name -np $np: not one 'wrote' line"; cat "$tmp/stdout"; fail=1; }
    same "$tmp/$name.threads" "$tmp/$name.np$np"
    # progress counts over every process: each sweep's last line reaches its whole count k/k
    tr '\r' '\n' <"$tmp/stderr" | grep -E " on $np processes in " >"$tmp/ends"
    [ -s "$tmp/ends" ] && ! grep -vE ": ([0-9]+)/\1 on $np processes in " "$tmp/ends" >/dev/null ||
      { echo "FAIL: $name -np $np: progress does not count over the processes"; cat "$tmp/ends"; fail=1; }
  done
}

check lk-map lk-map --set analysis.grid_spacing=0.02
check chart chart --set analysis.chart_points=7
check potential-map potential-map --set analysis.target_grid_spacing=0.1 --set 'analysis.potential.grid=[12,6]'
check basin basin --set basin.grid_spacing=0.08 --set basin.min_spacing=0.02 --set basin.delay_points=3 \
  --set basin.margin_resolution=0.05 --set basin.gain_points=2 --set basin.gain_grid_spacing=0.1
check pareto pareto --set design.pareto_warm_start=false --set design.pareto_points=3 \
  --set design.nlopt.max_evaluations=60 --set design.nlopt.local_evaluations=20

# Bad input: refused by every process, reported once, exit 2, nothing written.
run_mpi -np 2 "$bin" basin --set basin.min_spacing=0.007 --out "$tmp/bad" >"$tmp/stdout" 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] || { echo "FAIL: bad input under mpirun -> exit $rc (want 2)"; cat "$tmp/stderr"; fail=1; }
[ "$(grep -c '^error: .*basin.min_spacing' "$tmp/stderr")" -eq 1 ] || { echo "FAIL: bad input not reported once"; cat "$tmp/stderr"; fail=1; }
[ -e "$tmp/bad" ] && { echo "FAIL: bad input wrote $tmp/bad"; fail=1; }

# Processes given different inputs (issue 25: a different grid on the second process crashed the
# first with signal 11; a different command, or bad input on one process, crashed or hung): they
# agree on the command and the resolved configuration before any work, and a mismatch or a refusal
# on any one of them ends every process with one message naming it, exit 2, nothing written.
disagree() {  # disagree NAME "fragment" ARGS_OF_PROCESS_0 -- ARGS_OF_PROCESS_1
  local name="$1" frag="$2"; shift 2
  local a=() b=()
  while [ "$1" != "--" ]; do a+=("$1"); shift; done; shift; b=("$@")
  timeout 60 "$mpirun" --allow-run-as-root --oversubscribe --quiet -np 1 "$bin" "${a[@]}" --out "$tmp/$name" : \
    -np 1 "$bin" "${b[@]}" --out "$tmp/$name" >"$tmp/stdout" 2>"$tmp/stderr"; local rc=$?
  [ $rc -eq 2 ] || { echo "FAIL: $name -> exit $rc (want 2)"; cat "$tmp/stderr"; fail=1; }
  [ "$(grep -c '^error: ' "$tmp/stderr")" -eq 1 ] && grep -qF -- "$frag" "$tmp/stderr" ||
    { echo "FAIL: $name: not one message with '$frag'"; cat "$tmp/stderr"; fail=1; }
  ls -d "$tmp/$name"* >/dev/null 2>&1 && { echo "FAIL: $name left $(ls -d "$tmp/$name"*)"; fail=1; }
}
disagree grid "in [analysis], process 0 has 'grid_spacing = 0.01', process 1 'grid_spacing = 0.02'" \
  lk-map --no-figures --set analysis.grid_spacing=0.01 -- lk-map --no-figures --set analysis.grid_spacing=0.02
disagree command "process 0 has 'command: lk-map', process 1 'command: chart'" \
  lk-map --no-figures --set analysis.grid_spacing=0.02 -- chart --no-figures --set analysis.chart_points=5
disagree bad1 "process 1 of 2: Invalid analysis: analysis.grid_spacing = -1" \
  lk-map --no-figures -- lk-map --no-figures --set analysis.grid_spacing=-1
disagree bad0 "Invalid analysis: analysis.grid_spacing = -1" \
  lk-map --no-figures --set analysis.grid_spacing=-1 -- lk-map --no-figures
disagree usage "process 1 of 2: The following argument was not expected: --bogus" \
  basin --no-figures -- basin --no-figures --bogus
disagree resume "process 0 has 'resume: false', process 1 'resume: true'" \
  basin --no-figures --set basin.delay_points=0 -- basin --no-figures --set basin.delay_points=0 --resume
disagree file "process 1 of 2: Invalid configuration: --config $tmp/none.toml" \
  potential-map --no-figures -- potential-map --no-figures --config "$tmp/none.toml"

# A failing process: the job fails naming it, and no result (nor staging) is left, only the
# checkpoint of the work that finished.
run_mpi -np 2 -x MSKSTAB_FAIL_RANK=1 "$bin" basin --set basin.grid_spacing=0.08 --set basin.min_spacing=0.04 \
  --set basin.delay_points=0 --no-figures --out "$tmp/failed" >"$tmp/stdout" 2>"$tmp/stderr"; rc=$?
[ $rc -ne 0 ] || { echo "FAIL: a failing process did not fail the job"; fail=1; }
grep -q "process 1 of 2 failed: simulated failure" "$tmp/stderr" || { echo "FAIL: the failing process is not named"; cat "$tmp/stderr"; fail=1; }
left=$(cd "$tmp" && ls -d failed* 2>/dev/null | tr '\n' ' ')
[ "$left" = "failed.checkpoint " ] || { echo "FAIL: a failed job left '$left' (want only failed.checkpoint)"; fail=1; }
grep -q "finished work is kept in $tmp/failed.checkpoint" "$tmp/stderr" || { echo "FAIL: the kept checkpoint is not told"; cat "$tmp/stderr"; fail=1; }

# Checkpoint and resume: a run killed mid-way (SIGKILL, as a lost node: MSKSTAB_CHECKPOINT_KILL=n
# kills a process once it has written n records) or stopped (SIGTERM, as a scheduler does) and then
# resumed, with another number of processes or threads, gives the uninterrupted run's files.
ck=(basin --no-figures --set basin.grid_spacing=0.04 --set basin.min_spacing=0.01 --set basin.delay_points=3
    --set basin.margin_resolution=0.05)
"$bin" "${ck[@]}" --threads 2 --out "$tmp/ck.ref" >/dev/null 2>&1 || { echo "FAIL: checkpoint reference run"; fail=1; }
resumed() {  # resumed NAME: the killed run NAME has a checkpoint and no output; resume it and compare
  local name="$1"; shift
  [ -d "$tmp/$name.checkpoint" ] && [ ! -e "$tmp/$name" ] || { echo "FAIL: $name: no checkpoint, or an output"; fail=1; return; }
  "$@" "$bin" "${ck[@]}" --resume --out "$tmp/$name" >/dev/null 2>"$tmp/stderr" ||
    { echo "FAIL: resume of $name"; cat "$tmp/stderr"; fail=1; return; }
  grep -q "resuming from $tmp/$name.checkpoint" "$tmp/stderr" || { echo "FAIL: $name did not resume"; fail=1; }
  [ ! -e "$tmp/$name.checkpoint" ] || { echo "FAIL: $name: the checkpoint outlived the output"; fail=1; }
  ls -d "$tmp/$name".staging-* >/dev/null 2>&1 && { echo "FAIL: $name: a killed run's staging was left: $(ls -d "$tmp/$name".staging-*)"; fail=1; }
  same "$tmp/ck.ref" "$tmp/$name"
}
( MSKSTAB_CHECKPOINT_KILL=25 exec "$bin" "${ck[@]}" --threads 2 --checkpoint-every 0 --out "$tmp/ck1" >/dev/null 2>&1 ) 2>/dev/null; rc=$?
[ $rc -eq 137 ] || { echo "FAIL: the injected kill -> exit $rc (want 137)"; fail=1; }
# The last record cut short, as by a kill during a write: it is ignored.
last=$(ls "$tmp"/ck1.checkpoint/*.bin | tail -1); truncate -s -9 "$last"
# Refused: a fresh run over the checkpoint, and a resume with another configuration (exit 2, kept).
"$bin" "${ck[@]}" --out "$tmp/ck1" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && grep -q "continue it with --resume" "$tmp/stderr" || { echo "FAIL: a fresh run over a checkpoint -> $rc"; cat "$tmp/stderr"; fail=1; }
"$bin" "${ck[@]}" --set controller.delay=0.2 --resume --out "$tmp/ck1" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && grep -q "written by a different run (in \[controller\]" "$tmp/stderr" ||
  { echo "FAIL: a resume with another configuration -> $rc"; cat "$tmp/stderr"; fail=1; }
resumed ck1 run_mpi -np 3
# Killed under mpirun -np 2, resumed with threads, once mpirun's other process has ended (mpirun
# may return while it still ends it; the killed process may be left a zombie, which the resumed run
# counts as gone when it removes the killed run's staging directory).
run_mpi -np 2 -x MSKSTAB_CHECKPOINT_KILL=20 "$bin" "${ck[@]}" --threads 1 --checkpoint-every 0 --out "$tmp/ck2" >/dev/null 2>&1
for _ in $(seq 100); do
  grep -lsa -- "$tmp/[c]k2" /proc/[0-9]*/cmdline >/dev/null || break  # [c]: not this grep itself
  sleep 0.1
done
resumed ck2 env
# SIGTERM: exit 143, the finished chunks written at once (whatever the interval), then resumed.
"$bin" "${ck[@]}" --threads 1 --set basin.grid_spacing=0.01 --set basin.min_spacing=0.005 --out "$tmp/ck3" >/dev/null 2>"$tmp/stderr" &
pid=$!; sleep 2; kill -TERM $pid; wait $pid; rc=$?
[ $rc -eq 143 ] || { echo "FAIL: SIGTERM -> exit $rc (want 143)"; fail=1; }
grep -q "finished work is kept" "$tmp/stderr" || { echo "FAIL: SIGTERM kept no checkpoint"; cat "$tmp/stderr"; fail=1; }
ck=("${ck[@]}" --set basin.grid_spacing=0.01 --set basin.min_spacing=0.005)
"$bin" "${ck[@]}" --threads 2 --out "$tmp/ck.ref" >/dev/null 2>&1
resumed ck3 env

[ $fail -eq 0 ] && echo "mpi: all checks passed"
exit $fail
