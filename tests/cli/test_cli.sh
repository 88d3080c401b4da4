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
expect_bad "positive definite" simulate --set controller.fbff.kp=[0,12]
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
expect_bad "analysis.roots.collocation_points" roots --set analysis.roots.collocation_points=2
expect_bad "--solver"          tune --solver cplex
expect_bad "design.nlopt.algorithm"  tune --algorithm GN_NOPE --set design.nlopt.max_evaluations=5
expect_bad "design.kp_range"  pareto --set design.kp_range=[5,1]
expect_bad "force_design.kappa" design-force --set force_design.kappa=0
expect_bad "annulus"           potential --set scenario.x_d=[0.01,0.0]
expect_bad "annulus"           study --no-figures --set scenario.x_d=[0.9,0.1]
# Issue 29: gain schedules (knots out of order, no knots, a negative gamma or kp, values per knot).
expect_bad "controller.schedule.knots[2] = 0.2 s is not after" simulate --set controller.schedule.knots=[0.5,0.2] --set controller.schedule.kp=[4,12]
expect_bad "controller.schedule.knots = [] has 0 knots"        simulate --set controller.schedule.knots=[] --set controller.schedule.kp=[]
expect_bad "controller.schedule.gamma[1] = -5 N"               simulate --set controller.schedule.knots=[0,1] --set controller.schedule.gamma=[-5,200]
expect_bad "controller.schedule.kp[1] = 0 N/m"                 basin --set controller.schedule.knots=[0,1] --set controller.schedule.kp=[0,12]
expect_bad "controller.schedule.kv has 1 values for 2 knots"    tune --set controller.schedule.knots=[0,1] --set controller.schedule.kv=[2.5]
# Issue 28: figure formats and resolution; the key an unknown key most likely meant.
expect_bad '--format = "jpg"'  simulate --format jpg
expect_bad "--dpi = 5"         basin --dpi 5
# The error blend: three values, a zero error scale, knots beside it, no camera feedback.
expect_bad "controller.schedule.kp has 3 values; driven_by = \"error\" takes two" simulate --set controller.schedule.driven_by=\"error\" --set controller.schedule.error_scale=0.05 --set controller.schedule.kp=[20,16,12]
expect_bad "controller.schedule.error_scale = 0 m"             simulate --set controller.schedule.driven_by=\"error\" --set controller.schedule.error_scale=0 --set controller.schedule.kp=[20,12]
expect_bad "controller.schedule.knots is given with controller.schedule.driven_by = \"error\"" simulate --set controller.schedule.driven_by=\"error\" --set controller.schedule.error_scale=0.05 --set controller.schedule.knots=[0,1] --set controller.schedule.kp=[20,12]
expect_bad "controller.schedule.gamma[1] = -100 N"             simulate --set controller.schedule.driven_by=\"error\" --set controller.schedule.error_scale=0.05 --set controller.schedule.gamma=[-100,200]
expect_bad "basin.gain_points = 3 asks for a gain map over the gains that controller.schedule schedules" basin --set basin.gain_points=3 --set controller.schedule.knots=[0,1] --set controller.schedule.kp=[4,12]
expect_bad "design.schedule.error_scale = 0 m"                 tune-schedule --set design.schedule.driven_by=\"error\" --set design.schedule.error_scale=0
expect_bad "design.schedule.knots[3] = 0.3 s is not after knots[2] = 0.6 s" tune-schedule --set design.schedule.knots=[0,0.6,0.3]
expect_bad "design.schedule.knots = [] has 0 knots"          tune-schedule --set design.schedule.knots=[]
expect_bad "design.gamma_range"                              tune-schedule --set design.gamma_range=[-5,200]
expect_bad "design.perturbation.fraction = 0.7; it must be in [0, 0.5]" tune-schedule --set design.perturbation.fraction=0.7
expect_bad "design.perturbation.draws"                       tune --set design.perturbation.draws=0
expect_bad "did you mean controller.fbff.kp or controller.fb.kp or controller.schedule.kp?" simulate --set controller.Kp=3
expect_bad "did you mean scenario.t_final?" simulate --set scenario.t_fnal=3
# The reproducers of issue 11, one per defect class.
mkdir -p "$tmp/adir" && touch "$tmp/afile"
expect_bad "--threads"         lk-map --threads 40000
expect_bad "design.clamp_margin" simulate --set design.clamp_margin=nan
expect_bad "solver.step"       simulate --set controller.delay=0 --set solver.step=1e-19
expect_bad "analysis.grid_spacing" lk-map --set analysis.grid_spacing=1e-300
expect_bad "analysis.chart_points = 4294967298" chart --set analysis.chart_points=4294967298
expect_bad "design.ipopt.max_iterations" tune --set design.ipopt.max_iterations=9223372036854775807
expect_bad "controller.delay"  study --no-figures --set controller.delay=0
expect_bad "force_design.v_min" design-force --set force_design.v_min=inf
expect_bad "not a regular file" simulate --config "$tmp/adir"
expect_bad "scenario.t_final"  simulate --set scenario.t_final=1e9
expect_bad "controller.camera_rate" simulate --set controller.camera_rate=1e12
expect_bad "10000000000"       potential --set 'analysis.potential.grid=[1e10,24]'
expect_bad "analysis.potential.grid" potential --set 'analysis.potential.grid=[4.9,2.9]'
expect_bad "not expected"      roots --threads 2
# basin (issue 12): a grid with no point, spacings that do not nest, a target outside the workspace.
expect_bad "basin.grid_spacing" basin --set basin.grid_spacing=2 --set basin.min_spacing=2
expect_bad "basin.min_spacing"  basin --set basin.min_spacing=0.04
expect_bad "power of 2"         basin --set basin.min_spacing=0.007
expect_bad "annulus"            basin --set scenario.x_d=[0.9,0.1]
expect_bad "basin.delay_range"  basin --set basin.delay_range=[0.5,0.2]
expect_bad "kp-gamma"           basin --controller fb --set basin.gain_points=3 --set basin.gain_axes=\"kp-gamma\"
expect_bad "--over"             basin --over gains
"$bin" inspect --out "$tmp/adir" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && [ -z "$(ls -A "$tmp/adir")" ] || { echo "FAIL: inspect --out DIR -> exit $rc, left $(ls -A "$tmp/adir")"; fail=1; }
echo "keep me" > "$tmp/notes.txt"
"$bin" inspect --out "$tmp/notes.txt" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && [ "$(cat "$tmp/notes.txt")" = "keep me" ] && grep -qF "not an earlier" "$tmp/stderr" ||
  { echo "FAIL: inspect --out over a foreign file -> exit $rc"; cat "$tmp/stderr"; fail=1; }
"$bin" simulate --no-figures --out "$tmp/afile" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && [ -f "$tmp/afile" ] || { echo "FAIL: simulate --out FILE -> exit $rc"; fail=1; }
echo keep > "$tmp/adir/mine.txt"
"$bin" simulate --no-figures --out "$tmp/adir" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && [ -f "$tmp/adir/mine.txt" ] || { echo "FAIL: simulate into a foreign directory -> exit $rc"; fail=1; }
# paper-printed arrangement: K_ff is not positive definite, the force design's gamma is null; the study completes.
"$bin" study --no-figures --set muscles.arrangement=paper-printed --set design.nlopt.max_evaluations=3 \
  --set design.nlopt.local_evaluations=0 --set design.pareto_points=2 --set analysis.chart_points=4 \
  --set analysis.grid_spacing=0.06 --set analysis.target_grid_spacing=0.2 --set 'analysis.potential.grid=[8,4]' \
  --set basin.grid_spacing=0.1 --set basin.min_spacing=0.05 --set basin.delay_points=3 --set basin.gain_points=2 \
  --set basin.gain_grid_spacing=0.1 --set basin.max_horizon=10 --set basin.check_samples=20 \
  --threads 2 --out "$tmp/printed" >/dev/null 2>"$tmp/stderr" && [ -s "$tmp/printed/report.md" ] ||
  { echo "FAIL: study with the paper-printed arrangement"; tail -3 "$tmp/stderr"; fail=1; }
# A rerun replaces the directory whole: no file of the earlier command is left.
"$bin" roots --no-figures --out "$tmp/rerun" >/dev/null 2>&1
"$bin" simulate --no-figures --set solver.step=0.005 --out "$tmp/rerun" >/dev/null 2>&1
[ ! -e "$tmp/rerun/roots.json" ] && [ -s "$tmp/rerun/summary.json" ] || { echo "FAIL: rerun mixed outputs"; fail=1; }
# Two concurrent runs into one directory: one wins, whole (its trajectory ends at its own t_final).
"$bin" simulate --no-figures --set scenario.t_final=1 --out "$tmp/race" >/dev/null 2>&1 &
"$bin" simulate --no-figures --set scenario.t_final=2 --out "$tmp/race" >/dev/null 2>&1 &
wait
/usr/bin/python3 - "$tmp/race" <<'PY' || { echo "FAIL: concurrent runs mixed their files"; fail=1; }
import csv, json, sys
d = sys.argv[1]
t_last = float(list(csv.reader(open(f"{d}/trajectory.csv")))[-1][0])
t_final = json.load(open(f"{d}/summary.json"))["config"]["scenario"]["t_final"]
sys.exit(0 if abs(t_last - t_final) < 1e-9 else 1)
PY
ls -d "$tmp"/*.staging-* >/dev/null 2>&1 && { echo "FAIL: staging directories left: $(ls -d "$tmp"/*.staging-*)"; fail=1; }

# config prints a configuration with an unreachable target, and says so on stderr.
"$bin" config --set scenario.x_d=[0.9,0.1] >"$tmp/config.toml" 2>"$tmp/stderr" && grep -q "x_d = \[0.9, 0.1\]" "$tmp/config.toml" &&
  grep -qF "warning: Invalid scenario: scenario.x_d" "$tmp/stderr" ||
  { echo "FAIL: config with an unreachable x_d"; cat "$tmp/stderr"; fail=1; }
# Good input: inspect prints JSON with the documented keys; simulate writes its files.
"$bin" inspect --out "$tmp/inspect.json" >"$tmp/inspect_stdout" || { echo "FAIL: inspect"; fail=1; }
"$bin" inspect --out "$tmp/inspect.json" >/dev/null || { echo "FAIL: inspect over its own earlier output"; fail=1; }
for key in theta_d x_d J W Jhat q_d v_d v_d_positive M K_ff K_ff_eigenvalues; do
  grep -q "\"$key\"" "$tmp/inspect.json" || { echo "FAIL: inspect lacks $key"; fail=1; }
done
"$bin" simulate --no-figures --set solver.step=0.005 --out "$tmp/sim" >/dev/null || { echo "FAIL: simulate"; fail=1; }
for f in trajectory.csv summary.json; do [ -s "$tmp/sim/$f" ] || { echo "FAIL: simulate did not write $f"; fail=1; }; done
head -1 "$tmp/sim/trajectory.csv" | grep -q "t \[s\],x \[m\]" || { echo "FAIL: trajectory header"; fail=1; }
if grep -qi nan "$tmp/sim/trajectory.csv" "$tmp/sim/summary.json"; then echo "FAIL: NaN in output"; fail=1; fi
"$bin" roots --controller fb --format png,svg --out "$tmp/roots" >/dev/null || { echo "FAIL: roots"; fail=1; }
[ -s "$tmp/roots/roots.png" ] && [ -s "$tmp/roots/roots.svg" ] || { echo "FAIL: roots drew no figure"; fail=1; }
grep -q '"unstable_count": 2' "$tmp/roots/roots.json" || { echo "FAIL: roots of FB"; fail=1; }
for key in '"verdict": "unstable"' '"complete": true' '"count_in_region"' '"collocation_points_used"' '"region"'; do
  grep -qF "$key" "$tmp/roots/roots.json" || { echo "FAIL: roots.json lacks $key"; fail=1; }
done
# FB has no feedforward: inspect shows K_ff = 0, as the linearisation in roots.json does.
"$bin" inspect --set controller.kind=fb --out "$tmp/inspect_fb.json" >/dev/null || { echo "FAIL: inspect fb"; fail=1; }
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if j['K_ff']==[[0,0],[0,0]] and max(j['v_d'])==0 else 1)" \
  "$tmp/inspect_fb.json" || { echo "FAIL: inspect fb shows a feedforward stiffness"; fail=1; }
"$bin" tune-schedule --solver ipopt --set design.ipopt.max_iterations=3 --out "$tmp/schedule" >/dev/null 2>&1 ||
  { echo "FAIL: tune-schedule"; fail=1; }
for f in best.json history.csv schedule.csv gradient_check.csv schedule.png gradient_check.png convergence.png; do
  [ -s "$tmp/schedule/$f" ] || { echo "FAIL: tune-schedule wrote no $f"; fail=1; }
done
"$bin" design-force --out "$tmp/force" >/dev/null || { echo "FAIL: design-force"; fail=1; }
[ -s "$tmp/force/design_force.png" ] || { echo "FAIL: design-force drew no figure"; fail=1; }
grep -q '"status": "converged_locally"' "$tmp/force/design_force.json" || { echo "FAIL: design-force status"; fail=1; }
if grep -rqi nan "$tmp/roots" "$tmp/force"; then echo "FAIL: NaN in output"; fail=1; fi
# mjcf: the paper's arm as a MuJoCo model (six tendons); the printed muscles are no paths: exit 2, no output.
"$bin" mjcf >"$tmp/arm.xml" || { echo "FAIL: mjcf"; fail=1; }
[ "$(grep -c '<spatial' "$tmp/arm.xml")" -eq 6 ] || { echo "FAIL: mjcf does not write six tendons"; fail=1; }
"$bin" mjcf --set muscles.arrangement=paper-printed >"$tmp/printed.xml" 2>"$tmp/stderr"; rc=$?
{ [ $rc -eq 2 ] && grep -q "no attachment points" "$tmp/stderr" && [ ! -s "$tmp/printed.xml" ]; } ||
  { echo "FAIL: mjcf of the printed muscles -> exit $rc"; cat "$tmp/stderr"; fail=1; }
# Other arms (arm.preset, arm.mjcf): every command takes them (lk-map on two joints only, naming the
# key); bad arms and postures name theirs.
"$bin" simulate --no-figures --set 'arm.preset="three-link-10"' --out "$tmp/three" >/dev/null ||
  { echo "FAIL: simulate three-link-10"; fail=1; }
head -1 "$tmp/three/trajectory.csv" | grep -q 'theta3 \[rad\].*alpha10 \[N\]' ||
  { echo "FAIL: three-link trajectory.csv header"; head -1 "$tmp/three/trajectory.csv"; fail=1; }
grep -q '"name": "three-link-10"' "$tmp/three/summary.json" || { echo "FAIL: three-link summary"; fail=1; }
"$bin" mjcf --set 'arm.preset="two-link-8"' >"$tmp/eight.xml" || { echo "FAIL: mjcf two-link-8"; fail=1; }
[ "$(grep -c '<spatial' "$tmp/eight.xml")" -eq 8 ] || { echo "FAIL: mjcf two-link-8 tendons"; fail=1; }
printf 'scenario.t_final = 0.5\narm.mjcf = "eight.xml"\n' >"$tmp/eight.toml"
"$bin" simulate --no-figures --config "$tmp/eight.toml" --out "$tmp/eight" >/dev/null 2>"$tmp/stderr" ||
  { echo "FAIL: simulate arm.mjcf"; cat "$tmp/stderr"; fail=1; }
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if len(j['v_d'])==8 else 1)" \
  "$tmp/eight/summary.json" || { echo "FAIL: simulate arm.mjcf: v_d"; fail=1; }
"$bin" inspect --set 'arm.preset="three-link-10"' >"$tmp/inspect3.json" || { echo "FAIL: inspect three-link"; fail=1; }
grep -q K_ff_null_space_eigenvalues "$tmp/inspect3.json" || { echo "FAIL: inspect three-link null space"; fail=1; }
"$bin" roots --set 'arm.preset="three-link-10"' --out "$tmp/roots3" >/dev/null 2>"$tmp/stderr" ||
  { echo "FAIL: roots three-link"; cat "$tmp/stderr"; fail=1; }
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if len(j['linearization']['M'])==3 and j['verdict']=='stable' else 1)" \
  "$tmp/roots3/roots.json" || { echo "FAIL: roots three-link: 3 x 3, stable"; fail=1; }
expect_bad 'arm.preset = "three-link-10"' lk-map --set 'arm.preset="three-link-10"'
"$bin" basin --no-figures --set 'arm.preset="two-link-4"' --set basin.grid_spacing=0.16 --set basin.min_spacing=0.16 \
  --set basin.delay_points=0 --out "$tmp/basin4" >/dev/null 2>"$tmp/stderr" ||
  { echo "FAIL: basin two-link-4"; cat "$tmp/stderr"; fail=1; }
grep -q '"arm": "two-link-4"' "$tmp/basin4/summary.json" && grep -q '"arm_model": "chain"' "$tmp/basin4/summary.json" ||
  { echo "FAIL: basin two-link-4 summary"; fail=1; }
expect_bad 'arm.preset'        simulate --set 'arm.preset="three-link"'
expect_bad 'scenario.posture'  simulate --set 'arm.preset="three-link-10"' --set 'scenario.posture=[0,1]'
expect_bad "beyond the arm's reach" simulate --set 'arm.preset="three-link-10"' --set 'scenario.x_d=[0.9,0.1]'
expect_bad "cannot be read"    simulate --set 'arm.mjcf="/nonexistent.xml"'
expect_bad "give one of them"  simulate --set 'arm.mjcf="/nonexistent.xml"' --set 'arm.preset="two-link-4"'
expect_bad "--theta and --x"   inspect --set 'arm.preset="two-link-4"' --theta 0.1,0.2
expect_bad "scenario.branch"   simulate --set 'scenario.posture=[0,1]'
"$bin" inspect --set 'arm.preset="two-link-4"' --set arm.m1=2 >/dev/null 2>"$tmp/stderr"
grep -q 'keys of the paper.s arm (arm.m1) do not apply' "$tmp/stderr" ||
  { echo "FAIL: no warning for arm.m1 under arm.preset"; cat "$tmp/stderr"; fail=1; }
expect_bad "6 entries"         inspect --set 'arm.preset="two-link-4"' --set 'controller.fbff.k_e=[1,1,1,1,1,1]'
expect_bad "at least two"      simulate --config "$src/tests/cli/one_link.toml"
# An arm of your own ([[arm.links]], [[arm.muscles]]): the shipped example runs; a bad one is named.
"$bin" simulate --no-figures --config "$src/configs/own_arm.toml" --out "$tmp/own" >/dev/null 2>"$tmp/stderr" ||
  { echo "FAIL: simulate configs/own_arm.toml"; cat "$tmp/stderr"; fail=1; }
grep -q '"name": "custom"' "$tmp/own/summary.json" && grep -q '"status": "settled"' "$tmp/own/summary.json" ||
  { echo "FAIL: own arm summary"; fail=1; }
"$bin" mjcf --config "$src/configs/own_arm.toml" >"$tmp/own.xml" && [ "$(grep -c '<spatial' "$tmp/own.xml")" -eq 6 ] ||
  { echo "FAIL: mjcf of the own arm"; fail=1; }
sed 's/^mass = 1.68$/mass = -1.68/' "$src/configs/own_arm.toml" >"$tmp/bad_own.toml"
expect_bad "arm.links[1].mass = -1.68" simulate --config "$tmp/bad_own.toml"
expect_bad "at least two"      basin --config "$src/tests/cli/one_link.toml"
expect_bad "at least two"      potential-map --config "$src/tests/cli/one_link.toml"
# A file-size limit (ulimit -f, like a full disk): the write fails with a message, exit 2, nothing left.
( ulimit -f 100; "$bin" simulate --no-figures --set scenario.t_final=100 --set solver.sample=0.001 \
    --out "$tmp/big" >/dev/null 2>"$tmp/stderr" ); rc=$?
[ $rc -eq 2 ] && grep -q "File too large" "$tmp/stderr" || { echo "FAIL: ulimit -f -> exit $rc"; cat "$tmp/stderr"; fail=1; }
ls -d "$tmp"/big* >/dev/null 2>&1 && { echo "FAIL: ulimit -f left $(ls -d "$tmp"/big*)"; fail=1; }
# SIGTERM and SIGINT during a long run: exit 128+signal, nothing left, an earlier output kept whole.
"$bin" roots --no-figures --out "$tmp/keep" >/dev/null 2>&1
for sig in TERM INT; do
  "$bin" study --no-figures --out "$tmp/keep" >/dev/null 2>"$tmp/stderr" &
  pid=$!; sleep 1.5; kill -$sig $pid; wait $pid; rc=$?
  want=$((128 + $(kill -l $sig)))
  [ $rc -eq $want ] || { echo "FAIL: SIG$sig during study -> exit $rc (want $want)"; cat "$tmp/stderr"; fail=1; }
  [ -s "$tmp/keep/roots.json" ] && [ ! -e "$tmp/keep/report.md" ] || { echo "FAIL: SIG$sig changed the earlier output"; fail=1; }
  ls -d "$tmp"/keep.staging-* >/dev/null 2>&1 && { echo "FAIL: SIG$sig left a staging directory"; fail=1; }
  # The finished chunks of its sweeps, if any, are kept for --resume, and the message says where.
  if [ -e "$tmp/keep.checkpoint" ]; then
    grep -q "finished work is kept in $tmp/keep.checkpoint" "$tmp/stderr" || { echo "FAIL: SIG$sig: checkpoint not told"; fail=1; }
    rm -rf "$tmp/keep.checkpoint"
  fi
done
# The reproducers of issue 25. Each refusal comes before any work (a timeout of a few seconds
# holds every one), with exit 2, the key named, and no output and no checkpoint left.
expect_quick_bad() {  # expect_quick_bad "fragment" args...: as expect_bad, within 20 s, no checkpoint
  local frag="$1"; shift
  local out="$tmp/q_$RANDOM"
  timeout 20 "$bin" "$@" --out "$out" >"$tmp/stdout" 2>"$tmp/stderr"; local rc=$?
  [ $rc -eq 2 ] && grep -qF -- "$frag" "$tmp/stderr" || { echo "FAIL: $* -> exit $rc (want 2, '$frag'):"; cat "$tmp/stderr"; fail=1; }
  ls -d "$out"* >/dev/null 2>&1 && { echo "FAIL: $* left $(ls -d "$out"*)"; fail=1; }
}
/usr/bin/python3 -c "print('a.' * 60000 + 'b = 1')" > "$tmp/deep.toml"
for cmd in config inspect; do
  "$bin" $cmd --config "$tmp/deep.toml" >/dev/null 2>"$tmp/stderr"; rc=$?
  [ $rc -eq 2 ] && grep -qF "deep.toml line 1: a key or value is nested deeper than 32 levels" "$tmp/stderr" ||
    { echo "FAIL: $cmd --config deep.toml -> exit $rc"; cat "$tmp/stderr"; fail=1; }
done
expect_quick_bad "nesting limit"      simulate --set "$(/usr/bin/python3 -c "print('a.' * 60000 + 'b=1')")"
expect_quick_bad "nesting limit"      simulate --set "x=$(/usr/bin/python3 -c "print('[' * 60000 + ']' * 60000)")"
expect_quick_bad "arm.m2 = 1e+308 kg" roots --set arm.m2=1e308
expect_quick_bad "arm.m2 = 1e+308 kg" simulate --set arm.m2=1e308
expect_quick_bad "controller.fbff.kp[1] = 1000000000 N/m" roots --set controller.fbff.kp=1e9
expect_quick_bad "basin.min_spacing = 0.00011 m makes a grid of" basin --set basin.grid_spacing=0.11264 \
  --set basin.min_spacing=0.00011 --set basin.delay_points=0
expect_quick_bad "GB (MSKSTAB_MAX_MEMORY_GB)" lk-map --set analysis.grid_spacing=0.00011
expect_quick_bad "basin.gain_grid_spacing = 1e-05 m" basin --set basin.gain_points=2 --set basin.gain_grid_spacing=1e-5
expect_quick_bad "one TOML value"     simulate --set $'arm.m1=1.68\nm2 = 300'
# A symbolic link as --out (to an empty directory, an earlier output, a foreign directory, nowhere):
# refused before the work, no checkpoint left for the retry to trip on.
mkdir -p "$tmp/lk_empty" "$tmp/lk_foreign" && echo mine > "$tmp/lk_foreign/notes.txt"
"$bin" roots --no-figures --out "$tmp/lk_earlier" >/dev/null 2>&1
for to in lk_empty lk_earlier lk_foreign lk_nowhere; do
  ln -sfn "$tmp/$to" "$tmp/lkl"
  timeout 20 "$bin" lk-map --no-figures --out "$tmp/lkl" >/dev/null 2>"$tmp/stderr"; rc=$?
  [ $rc -eq 2 ] && grep -qF "is a symbolic link" "$tmp/stderr" || { echo "FAIL: --out link to $to -> exit $rc"; cat "$tmp/stderr"; fail=1; }
  [ -e "$tmp/lkl.checkpoint" ] && { echo "FAIL: --out link to $to left a checkpoint"; fail=1; }
  rm -f "$tmp/lkl"
done
# A legal 255-byte --out name works (the staging name and the checkpoint fit beside it).
long="$tmp/$(printf 'n%.0s' $(seq 255))"
"$bin" simulate --no-figures --out "$long" >/dev/null 2>"$tmp/stderr" && [ -s "$long/summary.json" ] ||
  { echo "FAIL: a 255-byte --out name"; cat "$tmp/stderr"; fail=1; }
"$bin" lk-map --no-figures --set analysis.grid_spacing=0.05 --out "$long" >/dev/null 2>"$tmp/stderr" && [ -s "$long/lk_map.csv" ] ||
  { echo "FAIL: lk-map into a 255-byte --out name"; cat "$tmp/stderr"; fail=1; }
# A figure that cannot be written (a file-size limit, as a full disk): exit 2 naming the figure, no
# output committed (before: exit 0 and a truncated position.png).
( ulimit -f 46; "$bin" simulate --out "$tmp/fs2" >/dev/null 2>"$tmp/stderr" ); rc=$?
[ $rc -eq 2 ] && grep -qE "error: Invalid output: $tmp/fs2/[a-z]+\.png cannot be written \(File too large\)" "$tmp/stderr" ||
  { echo "FAIL: ulimit -f during the figures -> exit $rc"; cat "$tmp/stderr"; fail=1; }
ls -d "$tmp"/fs2* >/dev/null 2>&1 && { echo "FAIL: a failed figure left $(ls -d "$tmp"/fs2*)"; fail=1; }
# A checkpoint that never got its manifest, or whose first record was cut short (a full disk at
# SIGTERM: 1 KB holds no manifest, 4 KB a manifest and part of a record): not told as kept, nothing
# left, and the next run goes on, with or without --resume (before: every rerun exited 2).
mkdir -p "$tmp/small"
for kb in 1 4; do
  # A map still running at the SIGTERM: the full 5 mm grid at T = 0.7 s (about 67,000 runs up to 40 s)
  # on one thread; the refined 5 mm map at 0.3 s could end within the 2 s on a quiet machine.
  bash -c 'ulimit -f "$0"; exec "$@"' $kb "$bin" basin --no-figures --set basin.grid_spacing=0.005 --set basin.min_spacing=0.005 \
    --set basin.delay_points=0 --set controller.delay=0.7 --threads 1 --checkpoint-every 0 --out "$tmp/small/b" \
    >/dev/null 2>"$tmp/stderr" &
  pid=$!; sleep 2; kill -TERM $pid; wait $pid; rc=$?
  [ $rc -eq 143 ] && grep -q "cannot write the checkpoint" "$tmp/stderr" && ! grep -q "is kept" "$tmp/stderr" ||
    { echo "FAIL: SIGTERM with an unwritable checkpoint ($kb KB) -> exit $rc"; cat "$tmp/stderr"; fail=1; }
  [ $kb -eq 1 ] && [ -e "$tmp/small/b.checkpoint" ] && { echo "FAIL: an unwritable manifest left $(ls -A "$tmp/small/b.checkpoint")"; fail=1; }
  "$bin" basin --no-figures --set basin.grid_spacing=0.04 --set basin.min_spacing=0.02 --set basin.delay_points=0 \
    --out "$tmp/small/b" >/dev/null 2>"$tmp/stderr" && [ ! -e "$tmp/small/b.checkpoint" ] ||
    { echo "FAIL: the run after an unwritable checkpoint ($kb KB)"; cat "$tmp/stderr"; fail=1; }
done
for resume in "" --resume; do
  mkdir -p "$tmp/small/b.checkpoint" && : > "$tmp/small/b.checkpoint/.manifest-0-12345"
  "$bin" lk-map --no-figures --set analysis.grid_spacing=0.05 $resume --out "$tmp/small/b" >/dev/null 2>"$tmp/stderr" &&
    grep -q "holds no finished work" "$tmp/stderr" && [ ! -e "$tmp/small/b.checkpoint" ] ||
    { echo "FAIL: a checkpoint without a manifest blocks a run ($resume)"; cat "$tmp/stderr"; fail=1; }
done
mkdir -p "$tmp/dm.checkpoint/manifest.txt"
"$bin" lk-map --no-figures --resume --out "$tmp/dm" >/dev/null 2>"$tmp/stderr"; rc=$?
[ $rc -eq 2 ] && grep -qF "damaged (manifest.txt is not a file)" "$tmp/stderr" ||
  { echo "FAIL: manifest.txt as a directory -> exit $rc"; cat "$tmp/stderr"; fail=1; }
# tune says what it reached: a global stage alone ends by its budget, not "optimal".
"$bin" tune --no-figures --set design.nlopt.max_evaluations=20 --set design.nlopt.local_evaluations=0 --out "$tmp/tune" >/dev/null 2>&1
/usr/bin/python3 -c "import json,sys; j=json.load(open(sys.argv[1])); sys.exit(0 if (j['status'], j['converged']) == ('budget_exhausted', False) else 1)" \
  "$tmp/tune/best.json" || { echo "FAIL: tune status"; cat "$tmp/tune/best.json" | grep -E '"(status|converged|termination)"'; fail=1; }
[ $fail -eq 0 ] && echo "cli: all checks passed"
exit $fail
