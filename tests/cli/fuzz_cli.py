#!/usr/bin/python3
"""Seeded, corpus-driven trial of the command line (issue 11).

Generates inputs from the documented keys (the output of `mskstab config`): overrides with
out-of-range, non-finite, huge, wrong-type and malformed values, configuration files with mutated
or corrupted text, and bad command-line options; runs each through one command with cheap settings
and checks one of two outcomes:

  accepted  exit 0; --out holds the marker and one run's files; every JSON file is strict JSON
            without NaN or Infinity, every CSV cell is finite; no staging directory is left;
  refused   exit 2; stderr has one "error: ..." line, the last, that names a key, a table, an
            option or a line of the file (its other lines are progress); nothing is left at --out
            or beside it;
  cancelled a run sent SIGINT or SIGTERM (the "signal" inputs: default settings, a signal after
            0.02-1.5 s; or any run still going at the wall-clock bound --bound) exits 128+signal
            leaving nothing, or exit 0 with a whole output when it committed first.

Exit 1, death by a signal, or a run still alive 10 s after the signal fail the test.

  fuzz_cli.py MSKSTAB [--inputs N] [--seed S] [--bound SECONDS] [--jobs J] [--verbose]
"""
import argparse
import collections
import concurrent.futures
import json
import os
import random
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import tomllib

COMMANDS = ["inspect", "simulate", "roots", "lk-map", "chart", "potential", "potential-map", "tune",
            "pareto", "design-force", "basin", "study", "config"]
BASIN_CHEAP = {"basin.grid_spacing": "0.1", "basin.min_spacing": "0.05", "basin.delay_points": "3",
               "basin.margin_resolution": "0.05", "basin.gain_points": "2", "basin.gain_grid_spacing": "0.1"}
# Cheap settings per command, so that a few hundred runs take minutes; a mutation of the same key wins.
CHEAP = {
    "simulate": {"solver.step": "0.005", "scenario.t_final": "1.5"},
    "lk-map": {"analysis.grid_spacing": "0.05"},
    "chart": {"analysis.chart_points": "5"},
    "potential": {"analysis.potential_grid": "[8, 4]"},
    "potential-map": {"analysis.target_grid_spacing": "0.15", "analysis.potential_grid": "[8, 4]"},
    "tune": {"design.max_evaluations": "4", "design.local_evaluations": "0", "scenario.t_final": "1.5"},
    "pareto": {"design.max_evaluations": "3", "design.local_evaluations": "0", "design.pareto_points": "2",
               "scenario.t_final": "1.5"},
    "basin": BASIN_CHEAP,
    "study": {"design.max_evaluations": "3", "design.local_evaluations": "0", "design.pareto_points": "2",
              "analysis.chart_points": "4", "analysis.grid_spacing": "0.06",
              "analysis.target_grid_spacing": "0.2", "analysis.potential_grid": "[8, 4]", **BASIN_CHEAP},
}
WITH_FIGURES = {"simulate", "roots", "lk-map", "chart", "potential", "potential-map", "tune", "pareto",
                "design-force", "basin", "study"}
WITH_THREADS = {"lk-map", "chart", "potential-map", "basin", "study"}
NONFINITE = re.compile(r"^[+-]?(nan|inf|infinity)$", re.IGNORECASE)


def documented_keys(binary):
    """key -> (default TOML literal, quoted choices in its comment), from `mskstab config`
    (commented optional keys included)."""
    text = subprocess.run([binary, "config"], check=True, capture_output=True, text=True).stdout
    keys, table = {}, None
    for line in text.splitlines():
        header = re.match(r"^#?\s*(\[\[?)([A-Za-z0-9_.]+)\]\]?", line)
        if header:
            table = None if header.group(1) == "[[" else header.group(2)  # arrays of tables: not --set-able
            continue
        entry = re.match(r"^#?\s*([A-Za-z0-9_]+) = (.+?)\s\s+#(.*)$", line)
        if table and entry:
            keys[f"{table}.{entry.group(1)}"] = (entry.group(2), re.findall(r'"[^"]*"', entry.group(3)))
    tomllib.loads(text)  # the documented file itself must be valid TOML
    return keys


def mutate_number(rng, x):
    return rng.choice([0, -1, 1, -0.0, 0.5 * x, 2 * x, 10 * x, -x, x * 1e3, x * 1e-3, 1e-300, 1e300, 1e9,
                       4294967298, 2**31, 2**63 - 1, -(2**63), 1e-19, 3.5, float("nan"), float("inf"),
                       float("-inf")])


def literal(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if v != v:
            return "nan"
        if v in (float("inf"), float("-inf")):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(literal(e) for e in v) + "]"
    raise TypeError(v)


def plausible_value(rng, default, choices):
    """A value near the default: numbers scaled by [0.5, 2], another documented choice, a flipped flag."""
    parsed = tomllib.loads(f"v = {default}")["v"]
    def near(x):
        if isinstance(x, bool):
            return not x
        if isinstance(x, int):
            return max(0, round(x * rng.uniform(0.5, 2)))
        if isinstance(x, float):
            return x * rng.uniform(0.5, 2)
        return x
    if isinstance(parsed, str):
        return rng.choice(choices) if choices else default
    if isinstance(parsed, list):
        return literal([near(e) if not isinstance(e, list) else e for e in parsed])
    return literal(near(parsed))


def mutated_value(rng, default, choices):
    """A TOML literal for a key whose default literal is `default`: plausible or hostile."""
    if rng.random() < 0.6:
        return plausible_value(rng, default, choices)
    parsed = tomllib.loads(f"v = {default}")["v"]
    r = rng.random()
    if r < 0.45 and isinstance(parsed, (int, float)) and not isinstance(parsed, bool):
        return literal(mutate_number(rng, parsed))
    if r < 0.45 and isinstance(parsed, list) and parsed and all(isinstance(e, (int, float)) for e in parsed):
        v = list(parsed)
        i = rng.randrange(len(v))
        v[i] = mutate_number(rng, v[i])
        if rng.random() < 0.2:
            v = v[: rng.randrange(len(v))] if rng.random() < 0.5 else v + [v[0]]
        return literal(v)
    if r < 0.55 and isinstance(parsed, str):
        return rng.choice(['"default"', '"paper-printed"', '"custom"', '"rk4"', '"dopri5"', '"fb"', '"ff"',
                           '"fbff"', '"down"', '"nlopt"', '"ipopt"', '"GN_ISRES"', '"LN_BOBYQA"', '""',
                           '"GN_NOPE"', '"\\u0000"', '"' + "x" * 5000 + '"'])
    return rng.choice(["true", "false", '"12"', "[]", "[[1, 2]]", "{a = 1}", "[1, 2, 3, 4, 5, 6, 7]",
                       "1979-05-27", "0x10", "1_000", "+1e400", "9223372036854775808", "[1, \"a\"]",
                       default, default + default[-1:]])


def malformed_override(rng, key):
    return rng.choice([key, f"{key}=", f"={key}", f"{key}==1", f"{key}=[1,", f"{key}=1 2", f"{key}=\"",
                       f"{key}.sub=1", f"{key}[0]=1", f" {key} = 1", f"{key}=\x01", f"{key}=é", "=",
                       key.split(".")[0] + "=1", key + "x=1"])


def config_document(rng, keys, picked):
    """A TOML file with the picked keys (mutated values), sometimes with bytes corrupted."""
    tables = collections.defaultdict(list)
    for key, value in picked:
        table, name = key.rsplit(".", 1)
        tables[table].append(f"{name} = {value}")
    text = "".join(f"[{t}]\n" + "\n".join(lines) + "\n" for t, lines in tables.items())
    if rng.random() < 0.2 and text:
        b = bytearray(text.encode())
        for _ in range(rng.randint(1, 3)):
            b[rng.randrange(len(b))] = rng.randrange(256)
        return bytes(b)
    return text.encode()


def generate(rng, keys, index):
    """One input: (command, argv tail, config bytes or None, mutated keys, kind)."""
    command = COMMANDS[index % len(COMMANDS)]
    names = sorted(keys)
    cheap = CHEAP.get(command, {})
    picked = [(k, mutated_value(rng, cheap.get(k, keys[k][0]), keys[k][1]))
              for k in rng.sample(names, rng.randint(1, 3))]
    argv, config, kind, interrupt = [], None, "override", None
    r = rng.random()
    if r < 0.06 and command != "config":
        # An interrupted run: default (not cheap) settings, SIGINT or SIGTERM after a random time.
        kind = "signal"
        interrupt = (rng.choice([signal.SIGINT, signal.SIGTERM]), rng.uniform(0.02, 1.5))
        return command, argv, config, [], kind, interrupt
    if r < 0.15:
        kind = "malformed override"
        argv += ["--set", malformed_override(rng, picked[0][0])]
    elif r < 0.40:
        kind = "config file"
        config = config_document(rng, keys, picked)
    elif r < 0.50:
        kind = "option"
        option = rng.choice([
            ["--threads", rng.choice(["40000", "-1", "1e3", "x", "99999999999999999999", "1", "3"])],
            ["--controller", rng.choice(["pid", "", "fb", "ff"])], ["--over", rng.choice(["targets", "gains", ""])],
            ["--solver", rng.choice(["cplex", "ipopt"])],
            ["--algorithm", rng.choice(["GN_NOPE", "GN_ISRES", "LD_SLSQP", ""])],
            ["--sample", rng.choice(["0", "-1", "nan", "1e-12", "0.5"])],
            ["--theta", rng.choice(["1,1", "nan,1", "1", "a,b", "1e308,0"])], ["--x", rng.choice(["0.2,0.3", "5,5"])],
            ["--config", rng.choice(["/nonexistent.toml", "/tmp", "/dev/null"])], ["--bogus"]])
        argv += option
    if kind in ("override", "option"):
        for key, value in picked if kind == "override" else picked[:1] if rng.random() < 0.3 else []:
            argv += ["--set", f"{key}={value}"]
    base = [a for k, v in cheap.items() if k not in dict(picked) for a in ("--set", f"{k}={v}")]
    if command in WITH_FIGURES and rng.random() > 0.05:
        base.append("--no-figures")
    if command in WITH_THREADS and "--threads" not in argv:
        base += ["--threads", "2"]
    return command, base + argv, config, [k for k, _ in picked], kind, interrupt


def strict_json(path):
    def refuse(constant):
        raise ValueError(f"non-finite {constant}")
    with open(path, "rb") as f:
        json.loads(f.read(), parse_constant=refuse)


def check_files(out):
    """Problems with an accepted run's output (a file or a directory)."""
    problems = []
    if os.path.isfile(out):
        paths = [out]
    else:
        if not os.path.isfile(os.path.join(out, ".mskstab-output")):
            problems.append("no .mskstab-output marker")
        paths = [os.path.join(d, f) for d, _, fs in os.walk(out) for f in fs]
    for p in paths:
        if p.endswith(".tmp") or ".staging-" in p:
            problems.append(f"temporary file {p}")
        try:
            if p.endswith(".json"):
                strict_json(p)
            elif p.endswith(".csv"):
                with open(p, encoding="utf-8") as f:
                    for n, line in enumerate(f, 1):
                        bad = [c for c in line.strip().split(",") if NONFINITE.match(c.strip().strip('"'))]
                        if bad:
                            problems.append(f"{p}:{n}: non-finite {bad[0]}")
                            break
        except (ValueError, UnicodeDecodeError) as e:
            problems.append(f"{p}: {e}")
    return problems


def leftovers(work):
    return [f for f in os.listdir(work) if ".staging-" in f or f.endswith(".tmp")]


def run_one(binary, keys, case, bound):
    index, (command, argv, config, mutated, kind, interrupt) = case
    work = tempfile.mkdtemp(prefix=f"fuzz{index}-")
    try:
        out = os.path.join(work, "result.json" if command == "inspect" else "out")
        if config is not None:
            path = os.path.join(work, "input.toml")
            with open(path, "wb") as f:
                f.write(config)
            argv = ["--config", path] + argv
        full = [binary, command] + argv + ([] if command == "config" else ["--out", out])
        drawing = command in WITH_FIGURES and "--no-figures" not in argv  # matplotlib takes seconds
        proc = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True)
        sig, after = interrupt or (signal.SIGTERM, bound * (3 if drawing else 1))
        cancelled = False
        try:
            stdout, stderr = proc.communicate(timeout=after)
        except subprocess.TimeoutExpired:
            cancelled = True
            proc.send_signal(sig)
            try:
                stdout, stderr = proc.communicate(timeout=10)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.communicate()
                return command, kind, "fail", f"still alive 10 s after signal {sig}: {full}"
        rc = proc.returncode
        err = stderr.decode("utf-8", "replace")
        lines = [l for l in err.splitlines() if l.strip()]
        problems = []
        if cancelled and rc != 0:  # (exit 0: it committed before the signal; checked as accepted)
            outcome = "cancelled"
            # -sig: the signal came before main() installed its handlers (process start-up); then
            # nothing may have been written either.
            if rc not in (128 + sig, -sig):
                problems.append(f"exit {rc} after signal {sig} (want {128 + sig})")
            if os.path.exists(out):
                problems.append("the signal left the output")
        elif rc == 0:
            outcome = "accepted"
            if command == "config":
                try:
                    tomllib.loads(stdout.decode())
                except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
                    problems.append(f"config printed invalid TOML: {e}")
            elif not os.path.exists(out):
                problems.append("exit 0 but nothing at --out")
            else:
                problems += check_files(out)
        elif rc == 2:
            outcome = "refused"
            if not lines or not lines[-1].startswith("error: "):
                problems.append("no final 'error: ' line")
            elif len(lines[-1]) > 600:
                problems.append("message longer than 600 characters")
            elif not (any(k in lines[-1] for k in keys) or re.search(r"(^|\s)--[a-z]", lines[-1])
                      or any(re.search(rf"\b{t}\b", lines[-1]) for t in {k.split(".")[0] for k in keys})
                      or re.search(r"\.toml line \d+: |unknown key ", lines[-1])):
                problems.append("message names no key, option or file line")
            errors = [l for l in lines if l.startswith("error:")]
            if len(errors) != 1:
                problems.append(f"{len(errors)} error lines")
            if os.path.exists(out):
                problems.append("exit 2 but something was left at --out")
        else:
            outcome = "fail"
            problems.append(f"exit {rc}")
        problems += [f"left {f}" for f in leftovers(work)]
        named = outcome == "refused" and bool(lines) and any(k in lines[-1] for k in mutated)
        detail = "; ".join(problems) or (f"cancelled at the bound: {full}" if cancelled and not interrupt else "")
        if problems:
            detail = f"{detail}\n    {full}\n    stderr: {err.strip()[-800:]}"
            outcome = "fail"
        return command, kind, outcome + (" (names a mutated key)" if named else ""), detail
    finally:
        shutil.rmtree(work, ignore_errors=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("binary")
    p.add_argument("--inputs", type=int, default=int(os.environ.get("MSKSTAB_CLI_FUZZ_INPUTS", 360)))
    p.add_argument("--seed", type=int, default=int(os.environ.get("MSKSTAB_CLI_FUZZ_SEED", 1)))
    p.add_argument("--bound", type=float, default=20.0, help="wall-clock seconds before SIGTERM")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--verbose", action="store_true")
    a = p.parse_args()
    keys = documented_keys(a.binary)
    rng = random.Random(a.seed)
    cases = [(i, generate(rng, keys, i)) for i in range(a.inputs)]
    counts, failures = collections.Counter(), []
    with concurrent.futures.ThreadPoolExecutor(max_workers=a.jobs) as pool:
        for command, kind, outcome, detail in pool.map(lambda c: run_one(a.binary, keys, c, a.bound), cases):
            counts[(command, outcome.split(" (")[0])] += 1
            counts[("named", outcome)] += 1
            counts[("kind", kind, outcome.split(" (")[0])] += 1
            if outcome == "fail":
                failures.append(f"{command} [{kind}]: {detail}")
            elif detail and (a.verbose or outcome == "cancelled"):
                print(detail)
    print(f"cli fuzz: {a.inputs} inputs, seed {a.seed}, {len(keys)} documented keys")
    for command in COMMANDS:
        row = {o: counts[(command, o)] for o in ("accepted", "refused", "cancelled", "fail")}
        print(f"cli fuzz: {command:14s} " + "  ".join(f"{o} {n:3d}" for o, n in row.items()))
    for kind in ("override", "malformed override", "config file", "option", "signal"):
        row = {o: counts[("kind", kind, o)] for o in ("accepted", "refused", "cancelled", "fail")}
        print(f"cli fuzz: {kind:18s} " + "  ".join(f"{o} {n:3d}" for o, n in row.items()))
    refused = counts[("named", "refused")] + counts[("named", "refused (names a mutated key)")]
    print(f"cli fuzz: {counts[('named', 'refused (names a mutated key)')]} of {refused} refusals name a mutated key")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
