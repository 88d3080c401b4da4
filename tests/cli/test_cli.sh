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
expect_bad "need T > 0"        lk-map --set controller.delay=0
expect_bad "--controller"      roots --controller pid
expect_bad "annulus"           chart --set scenario.x_d=[0.9,0.1]
expect_bad "analysis.collocation_points" roots --set analysis.collocation_points=2
expect_bad "--solver"          tune --solver cplex
expect_bad "design.algorithm"  tune --algorithm GN_NOPE --set design.max_evaluations=5
expect_bad "design.kp_bounds"  pareto --set design.kp_bounds=[5,1]
expect_bad "design.force.kappa" design-force --set design.force.kappa=0
expect_bad "annulus"           potential --set scenario.x_d=[0.01,0.0]
expect_bad "annulus"           study --no-figures --set scenario.x_d=[0.9,0.1]

# Good input: inspect prints JSON with the documented keys; simulate writes its files.
"$bin" inspect --out "$tmp/inspect.json" >"$tmp/inspect_stdout" || { echo "FAIL: inspect"; fail=1; }
for key in theta_d x_d J W Jhat q_d v_d v_d_positive M K_ff K_ff_eigenvalues; do
  grep -q "\"$key\"" "$tmp/inspect.json" || { echo "FAIL: inspect lacks $key"; fail=1; }
done
"$bin" simulate --no-figures --set solver.step=0.005 --out "$tmp/sim" >/dev/null || { echo "FAIL: simulate"; fail=1; }
for f in trajectory.csv summary.json; do [ -s "$tmp/sim/$f" ] || { echo "FAIL: simulate did not write $f"; fail=1; }; done
head -1 "$tmp/sim/trajectory.csv" | grep -q "t \[s\],x \[m\]" || { echo "FAIL: trajectory header"; fail=1; }
if grep -qi nan "$tmp/sim/trajectory.csv" "$tmp/sim/summary.json"; then echo "FAIL: NaN in output"; fail=1; fi
"$bin" roots --controller fb --out "$tmp/roots" >/dev/null || { echo "FAIL: roots"; fail=1; }
grep -q '"unstable_count": 2' "$tmp/roots/roots.json" || { echo "FAIL: roots of FB"; fail=1; }
for key in '"verdict": "unstable"' '"complete": true' '"count_in_region"' '"collocation_points_used"' '"region"'; do
  grep -qF "$key" "$tmp/roots/roots.json" || { echo "FAIL: roots.json lacks $key"; fail=1; }
done
# FB has no feedforward: inspect shows K_ff = 0, as the linearisation in roots.json does.
"$bin" inspect --set controller.type=fb --out "$tmp/inspect_fb.json" >/dev/null || { echo "FAIL: inspect fb"; fail=1; }
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if j['K_ff']==[[0,0],[0,0]] and max(j['v_d'])==0 else 1)" \
  "$tmp/inspect_fb.json" || { echo "FAIL: inspect fb shows a feedforward stiffness"; fail=1; }
"$bin" design-force --out "$tmp/force" >/dev/null || { echo "FAIL: design-force"; fail=1; }
grep -q '"status": "optimal"' "$tmp/force/design_force.json" || { echo "FAIL: design-force status"; fail=1; }
if grep -rqi nan "$tmp/roots" "$tmp/force"; then echo "FAIL: NaN in output"; fail=1; fi
[ $fail -eq 0 ] && echo "cli: all checks passed"
exit $fail
