#!/usr/bin/env bash
# Bad input on the command line: one clear message naming the key, exit status 2, nothing written.
set -u
bin="$1"; src="$2"
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
fail=0
expect_bad() {  # expect_bad "fragment of the message" args...
  local frag="$1"; shift
  local out="$tmp/out_$RANDOM"
  "$bin" "$@" --out "$out" >"$tmp/stdout" 2>"$tmp/stderr"
  local rc=$?
  if [ $rc -ne 2 ]; then echo "FAIL: $* -> exit $rc (want 2)"; cat "$tmp/stderr"; fail=1; fi
  if ! grep -qF -- "$frag" "$tmp/stderr"; then echo "FAIL: $* -> message lacks '$frag':"; cat "$tmp/stderr"; fail=1; fi
  if [ -e "$out" ]; then echo "FAIL: $* wrote $out"; fail=1; fi
}
expect_bad "arm.m1"            inspect --set arm.m1=-2
expect_bad "unknown key arm.foo" inspect --set arm.foo=1
expect_bad "positive definite" simulate --set controller.fbff.Kp=[0,12]
expect_bad "controller.delay"  simulate --set controller.delay=-1
expect_bad "annulus"           simulate --set scenario.x_d=[0.9,0.1]
expect_bad "v_d["              simulate --set 'controller.fbff.k_e=[200,0,0,0,0,0]'
expect_bad "scenario.t_final"  simulate --set scenario.t_final=0
expect_bad "solver.step"       simulate --set solver.step=0
expect_bad "solver.step"       simulate --set solver.step=0.4
expect_bad "solver.abs_tol"    simulate --set solver.abs_tol=0.5
expect_bad "--controller"      simulate --controller pid
expect_bad "cannot be read"    simulate --config /nonexistent.toml
expect_bad "rank < 2"          inspect --config "$src/tests/cli/rank_deficient.toml"

# Good input: inspect prints JSON with the documented keys; simulate writes its files.
"$bin" inspect --out "$tmp/inspect.json" >"$tmp/inspect_stdout" || { echo "FAIL: inspect"; fail=1; }
for key in theta_d x_d J W Jhat q_d v_d v_d_positive M K_ff K_ff_eigenvalues; do
  grep -q "\"$key\"" "$tmp/inspect.json" || { echo "FAIL: inspect lacks $key"; fail=1; }
done
"$bin" simulate --no-figures --set solver.step=0.005 --out "$tmp/sim" >/dev/null || { echo "FAIL: simulate"; fail=1; }
for f in trajectory.csv summary.json; do [ -s "$tmp/sim/$f" ] || { echo "FAIL: simulate did not write $f"; fail=1; }; done
head -1 "$tmp/sim/trajectory.csv" | grep -q "t \[s\],x \[m\]" || { echo "FAIL: trajectory header"; fail=1; }
if grep -qi nan "$tmp/sim/trajectory.csv" "$tmp/sim/summary.json"; then echo "FAIL: NaN in output"; fail=1; fi
[ $fail -eq 0 ] && echo "cli: all checks passed"
exit $fail
