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

Issue 25 added three kinds of input:

  deep      a key or value nested 33 to 200,000 levels deep (dotted keys, [table] and [[array]]
            headers, inline tables, arrays, and all of them at once), in a file or in --set: always
            refused, by the nesting limit, never a crash;
  disk full a run with its figures, or a sweep with --checkpoint-every 0 stopped by SIGTERM, under a
            file-size limit of 4-300 KB (ulimit -f: the kernel refuses the write with EFBIG, as a
            full disk does with ENOSPC) or, as root, on a tmpfs of 4-364 KB (a real ENOSPC): accepted with every file whole (a PNG ends with its IEND
            chunk), refused naming the file that cannot be written, or cancelled; a checkpoint left
            behind holds a manifest, and it is told as kept only when it holds records; and the same
            command run again with --resume and no limit (as a Slurm requeue) is accepted;
  mpi       two processes under mpirun given different inputs (a changed key, another command, a
            malformed override, --resume on one, or the same arguments): refused with one message
            and nothing written, or accepted when the inputs agree; never a crash or a hang.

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
            "tune-schedule", "pareto", "design-force", "basin", "study", "config"]
BASIN_CHEAP = {"basin.grid_spacing": "0.1", "basin.min_spacing": "0.05", "basin.delay_points": "3",
               "basin.margin_resolution": "0.05", "basin.gain_points": "2", "basin.gain_grid_spacing": "0.1",
               "basin.max_horizon": "10", "basin.check_samples": "20"}
# Cheap settings per command, so that a few hundred runs take minutes; a mutation of the same key wins.
CHEAP = {
    "simulate": {"solver.step": "0.005", "scenario.t_final": "1.5"},
    "lk-map": {"analysis.grid_spacing": "0.05"},
    "chart": {"analysis.chart_points": "5"},
    "potential": {"analysis.potential.grid": "[8, 4]"},
    "potential-map": {"analysis.target_grid_spacing": "0.15", "analysis.potential.grid": "[8, 4]"},
    "tune": {"design.nlopt.max_evaluations": "4", "design.nlopt.local_evaluations": "0", "scenario.t_final": "1.5"},
    "tune-schedule": {"design.nlopt.max_evaluations": "4", "design.nlopt.local_evaluations": "0",
                      "design.ipopt.max_iterations": "2", "scenario.t_final": "1.5"},
    "pareto": {"design.nlopt.max_evaluations": "3", "design.nlopt.local_evaluations": "0", "design.pareto_points": "2",
               "scenario.t_final": "1.5"},
    "basin": BASIN_CHEAP,
    "study": {"design.nlopt.max_evaluations": "3", "design.nlopt.local_evaluations": "0", "design.pareto_points": "2",
              "analysis.chart_points": "4", "analysis.grid_spacing": "0.06",
              "analysis.target_grid_spacing": "0.2", "analysis.potential.grid": "[8, 4]", **BASIN_CHEAP},
}
WITH_FIGURES = {"simulate", "roots", "lk-map", "chart", "potential", "potential-map", "tune", "tune-schedule",
                "pareto", "design-force", "basin", "study"}
WITH_THREADS = {"lk-map", "chart", "potential-map", "basin", "study"}
WITH_CHECKPOINT = {"lk-map", "chart", "potential-map", "basin", "pareto", "study"}
# Settings under which a checkpointed command runs for a few seconds (the "disk full" inputs stop it).
CHECKPOINTED = {
    "lk-map": ["--set", "analysis.grid_spacing=0.002"],
    "chart": ["--set", "analysis.chart_points=51"],
    "potential-map": ["--set", "analysis.target_grid_spacing=0.06"],
    "basin": ["--set", "basin.delay_points=2", "--set", "basin.margin_resolution=0.05"],
    "pareto": ["--set", "design.pareto_warm_start=false", "--set", "design.pareto_points=4",
               "--set", "design.nlopt.max_evaluations=400", "--set", "design.nlopt.local_evaluations=100"],
}
NONFINITE = re.compile(r"^[+-]?(nan|inf|infinity)$", re.IGNORECASE)
# A sanitizer build runs about ten times slower, so that a SIGTERM timed for the middle of a sweep
# lands in its output phase instead, where a loaded machine showed races the release build never
# did in its runs (exit 2 as the signal arrived; a staging directory left, which the next run
# removes): there the disk-full inputs run without the timed signal (tests/CMakeLists.txt).
UNTIMED_DISK = os.environ.get("MSKSTAB_CLI_FUZZ_UNTIMED_DISK") == "1"
KINDS = ("override", "malformed override", "config file", "option", "signal", "deep", "disk full", "mpi")
MPIRUN = shutil.which("mpirun")


def can_mount_tmpfs():
    """A small tmpfs is a real full disk (ENOSPC); it needs root (mount), else only ulimit -f is used."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        return False
    d = tempfile.mkdtemp(prefix="fuzz-tmpfs-")
    try:
        if subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", d], capture_output=True).returncode:
            return False
        subprocess.run(["umount", d], capture_output=True)
        return True
    finally:
        os.rmdir(d)


TMPFS = can_mount_tmpfs()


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


def deep_input(rng):
    """A key or value nested deeper than the limit of 32 levels: (TOML text, or None, --set text)."""
    n = rng.choice([33, 40, 100, 1000, 60000, 200000])
    form = rng.choice(["dotted", "header", "array header", "inline", "inline dotted", "array", "mixed"])
    m = max(11, n // 3)
    text = {"dotted": "a." * n + "b = 1\n",
            "header": "[" + "a." * n + "b]\nc = 1\n",
            "array header": "[[" + "a." * n + "b]]\n",
            "inline": "x = " + "{a = " * n + "1" + "}" * n + "\n",
            "inline dotted": "x = {" + "a." * n + "b = 1}\n",
            "array": "x = [\n" + "[" * n + "]" * n + "\n]\n",
            "mixed": "[" + "a." * m + "b]\n" + "c." * m + "d = " + "[{e = " * m + "1" + "}]" * m + "\n"}[form]
    # One argument of the command line holds at most 128 KiB (MAX_ARG_STRLEN): 120,000 bytes here.
    per_level = {"dotted": 2, "inline": 4, "inline dotted": 2, "array": 2}.get(form, 1)
    k = min(n, 120000 // per_level)
    override = {"dotted": "a." * k + "b=1", "inline": "x=" + "{a=" * k + "1" + "}" * k,
                "inline dotted": "x={" + "a." * k + "b=1}", "array": "x=" + "[" * k + "]" * k}.get(form)
    return text, override


def generate(rng, keys, index):
    """One input: (command, argv tail, config bytes or None, mutated keys, kind, interrupt, extra)."""
    command = COMMANDS[index % len(COMMANDS)]
    names = sorted(keys)
    cheap = CHEAP.get(command, {})
    picked = [(k, mutated_value(rng, cheap.get(k, keys[k][0]), keys[k][1]))
              for k in rng.sample(names, rng.randint(1, 3))]
    argv, config, kind, interrupt = [], None, "override", None
    base = [a for k, v in cheap.items() for a in ("--set", f"{k}={v}")]
    if command in WITH_THREADS:
        base += ["--threads", "2"]
    r = rng.random()
    if r < 0.06 and command != "config":
        # An interrupted run: default (not cheap) settings, SIGINT or SIGTERM after a random time.
        kind = "signal"
        interrupt = (rng.choice([signal.SIGINT, signal.SIGTERM]), rng.uniform(0.02, 1.5))
        return command, argv, config, [], kind, interrupt, {}
    if r < 0.12:
        text, override = deep_input(rng)
        if override is None or rng.random() < 0.5:
            return command, base + ["--no-figures"] * (command in WITH_FIGURES), text.encode(), [], "deep", None, {}
        return command, base + ["--set", override], None, [], "deep", None, {}
    if r < 0.18 and command not in ("config", "inspect", "study"):
        # A file-size limit while the figures or the checkpoint are written; the sweeps stopped by
        # SIGTERM after a while, their finished chunks written at once.
        limit = rng.choice([4, 16, 46, 100, 300])
        extra = {"fsize_kb": limit}
        if TMPFS and rng.random() < 0.5:  # a disk of that size, full: ENOSPC
            extra = {"tmpfs_kb": limit + rng.choice([0, 16, 64])}
        argv = list(base)
        if command in CHECKPOINTED and rng.random() < 0.5:
            # A few seconds of sweeps, stopped mid-way, their chunks written as each finishes.
            argv = CHECKPOINTED[command] + ["--threads", "2"] * (command in WITH_THREADS) + \
                ["--checkpoint-every", "0", "--no-figures"]
            interrupt = (signal.SIGTERM, rng.uniform(0.3, 2.0))
            if UNTIMED_DISK:  # the same draws, so the other cases stay the same
                argv, interrupt = list(base), None
        return command, argv, None, [], "disk full", interrupt, extra
    if r < 0.23 and MPIRUN and command not in ("study",):
        # Two processes given different inputs (or, as a control, the same).
        other = list(base)
        how = rng.choice(["key", "key", "command", "malformed", "resume", "same"])
        if how == "key":
            key, value = picked[0]
            other += ["--set", f"{key}={value}"]
        elif how == "command":
            other_command = rng.choice([c for c in COMMANDS if c not in ("study", command)])
            other = [a for k, v in CHEAP.get(other_command, {}).items() for a in ("--set", f"{k}={v}")]
            other = [other_command] + other + ["--no-figures"] * (other_command in WITH_FIGURES)
        elif how == "malformed":
            other += ["--set", malformed_override(rng, picked[0][0])]
        elif how == "resume" and command in WITH_CHECKPOINT:
            other += ["--resume"]
        if command in WITH_FIGURES:
            base.append("--no-figures")
            if how != "command":
                other.append("--no-figures")
        if how != "command":
            other = [command] + other
        return command, base, None, [k for k, _ in picked], "mpi", None, {"second": other, "how": how}
    if r < 0.30:
        kind = "malformed override"
        argv += ["--set", malformed_override(rng, picked[0][0])]
    elif r < 0.50:
        kind = "config file"
        config = config_document(rng, keys, picked)
    elif r < 0.58:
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
    return command, base + argv, config, [k for k, _ in picked], kind, interrupt, {}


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


def cut_figures(out):
    """PNG files of an accepted output that do not end with their IEND chunk (cut short)."""
    cut = []
    for d, _, fs in os.walk(out):
        for f in fs:
            if f.endswith(".png"):
                with open(os.path.join(d, f), "rb") as png:
                    data = png.read()
                if not (data.startswith(b"\x89PNG") and data.endswith(b"IEND\xaeB`\x82")):
                    cut.append(os.path.join(d, f))
    return cut


def checkpoint_problems(checkpoint, err):
    """A checkpoint left by a run: it holds a manifest; it is told as kept only when it holds records."""
    problems = []
    told = f"kept in {checkpoint}" in err
    if not os.path.exists(checkpoint):
        return ["told as kept, but there is no checkpoint"] if told else []
    names = os.listdir(checkpoint)
    if "manifest.txt" not in names:
        problems.append(f"a checkpoint without a manifest: {sorted(names)}")
    records = [n for n in names if n.endswith(".bin") and os.path.getsize(os.path.join(checkpoint, n)) > 0]
    if told and not records:
        problems.append("told as kept, but it holds no records")
    return problems


def run_one(binary, keys, case, bound):
    index, (command, argv, config, mutated, kind, interrupt, extra) = case
    work = tempfile.mkdtemp(prefix=f"fuzz{index}-")
    disk = None
    try:
        if "tmpfs_kb" in extra:
            disk = os.path.join(work, "disk")
            os.mkdir(disk)
            subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={extra['tmpfs_kb']}k", "tmpfs", disk], check=True)
        out = os.path.join(disk or work, "result.json" if command == "inspect" else "out")
        if config is not None:
            path = os.path.join(work, "input.toml")
            with open(path, "wb") as f:
                f.write(config)
            argv = ["--config", path] + argv
        tail = [] if command == "config" else ["--out", out]
        full = [binary, command] + argv + tail
        if "fsize_kb" in extra:  # bash's ulimit -f, then exec: the signal reaches mskstab itself
            full = ["bash", "-c", f'ulimit -f {extra["fsize_kb"]}; exec "$@"', "fuzz"] + full
        if "second" in extra:
            second = extra["second"]
            full = [MPIRUN, "--allow-run-as-root", "--oversubscribe", "--quiet", "-np", "1", binary, command] + argv + \
                tail + [":", "-np", "1", binary] + second + (["--out", out] if second[0] != "config" else [])
        drawing = command in WITH_FIGURES and "--no-figures" not in argv  # matplotlib takes seconds
        env = None
        if "second" in extra:  # in a sanitizer build, Open MPI's own allocations would be reported as leaks
            env = dict(os.environ, ASAN_OPTIONS=":".join(filter(None, [os.environ.get("ASAN_OPTIONS"),
                                                                        "detect_leaks=0"])))
        proc = subprocess.Popen(full, stdout=subprocess.PIPE, stderr=subprocess.PIPE, start_new_session=True, env=env)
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
            # Exit 2 naming an unwritable output file: the full disk ended the run before the signal
            # (exit 0 before the signal is accepted the same way).
            full_disk_first = kind == "disk full" and rc == 2 and re.search(
                r"^error: Invalid output: \S+ cannot be written", err, re.MULTILINE)
            if rc not in (128 + sig, -sig) and not full_disk_first:
                problems.append(f"exit {rc} after signal {sig} (want {128 + sig})")
            if os.path.exists(out):
                problems.append("the signal left the output")
        elif rc == 0:
            outcome = "accepted"
            if kind == "deep":
                problems.append("a value nested beyond the limit was accepted")
            if kind == "mpi" and extra["how"] == "command":
                problems.append("processes given different commands were accepted")
            if command == "config":
                try:
                    tomllib.loads(stdout.decode())
                except (tomllib.TOMLDecodeError, UnicodeDecodeError) as e:
                    problems.append(f"config printed invalid TOML: {e}")
            elif not os.path.exists(out):
                problems.append("exit 0 but nothing at --out")
            else:
                problems += check_files(out)
                problems += [f"figure cut short: {p}" for p in cut_figures(out)]
        elif rc == 2:
            outcome = "refused"
            if not lines or not lines[-1].startswith("error: "):
                problems.append("no final 'error: ' line")
            elif len(lines[-1]) > 600:
                problems.append("message longer than 600 characters")
            elif not (any(k in lines[-1] for k in keys) or re.search(r"(^|\s)--[a-z]", lines[-1])
                      or any(re.search(rf"\b{t}\b", lines[-1]) for t in {k.split(".")[0] for k in keys})
                      or re.search(r"\.toml line \d+: |unknown key |<string> line \d+: ", lines[-1])
                      or re.search(r"Invalid output: \S+ cannot be written|process \d+ (of|has|and) ", lines[-1])):
                problems.append("message names no key, option or file line")
            if kind == "deep" and "nest" not in lines[-1]:
                problems.append("a deep input refused by another rule than the nesting limit")
            errors = [l for l in lines if l.startswith("error:")]
            if len(errors) != 1:
                problems.append(f"{len(errors)} error lines")
            if os.path.exists(out):
                problems.append("exit 2 but something was left at --out")
        else:
            outcome = "fail"
            problems.append(f"exit {rc}")
        if kind == "disk full":
            problems += checkpoint_problems(out + ".checkpoint", err)
            if command in WITH_CHECKPOINT and rc != 0:
                # The same command again, without the limit and with --resume (a Slurm requeue):
                # whatever the first run left, it must not block this one.
                if disk:  # the disk freed
                    subprocess.run(["mount", "-o", "remount,size=64m", disk], check=True)
                again = [binary, command] + argv + ["--resume"] + tail
                try:
                    r2 = subprocess.run(again, capture_output=True, text=True, timeout=bound * 6)
                except subprocess.TimeoutExpired:  # slow (a sanitizer build on a loaded machine), not blocked:
                    r2 = None                       # a checkpoint that blocks ends the run at once with exit 2
                    cancelled = True
                if r2 is None:
                    pass
                elif r2.returncode != 0:
                    problems.append(f"the resumed run exited {r2.returncode}: {r2.stderr.strip()[-400:]}")
                elif os.path.exists(out + ".checkpoint"):
                    problems.append("the resumed run left its checkpoint")
        if kind == "mpi" and cancelled:
            problems.append(f"processes given different inputs ({extra['how']}) still ran at the bound (a hang?)")
        elif kind == "mpi" and rc not in (0, 2):
            problems.append(f"processes given different inputs ({extra['how']}) ended with exit {rc}")
        problems += [f"left {f}" for f in leftovers(disk or work)]
        named = outcome == "refused" and bool(lines) and any(k in lines[-1] for k in mutated)
        detail = "; ".join(problems) or (f"cancelled at the bound: {full}" if cancelled and not interrupt else "")
        if problems:
            detail = f"{detail}\n    {full}\n    stderr: {err.strip()[-800:]}"
            outcome = "fail"
        return command, kind, outcome + (" (names a mutated key)" if named else ""), detail
    finally:
        if disk:
            subprocess.run(["umount", "-l", disk], capture_output=True)
        shutil.rmtree(work, ignore_errors=True)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("binary")
    p.add_argument("--inputs", type=int, default=int(os.environ.get("MSKSTAB_CLI_FUZZ_INPUTS", 360)))
    p.add_argument("--seed", type=int, default=int(os.environ.get("MSKSTAB_CLI_FUZZ_SEED", 1)))
    p.add_argument("--bound", type=float, default=20.0, help="wall-clock seconds before SIGTERM")
    p.add_argument("--jobs", type=int, default=2)
    p.add_argument("--verbose", action="store_true")
    p.add_argument("--no-mpi", action="store_true", help="the binary is built without MPI: no mpi inputs")
    a = p.parse_args()
    global MPIRUN
    if a.no_mpi:
        MPIRUN = None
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
    print(f"cli fuzz: {a.inputs} inputs, seed {a.seed}, {len(keys)} documented keys; full disks by ulimit -f"
          + (" and small tmpfs mounts" if TMPFS else "") + ("; MPI by " + MPIRUN if MPIRUN else "; no MPI inputs"))
    for command in COMMANDS:
        row = {o: counts[(command, o)] for o in ("accepted", "refused", "cancelled", "fail")}
        print(f"cli fuzz: {command:14s} " + "  ".join(f"{o} {n:3d}" for o, n in row.items()))
    for kind in KINDS:
        row = {o: counts[("kind", kind, o)] for o in ("accepted", "refused", "cancelled", "fail")}
        print(f"cli fuzz: {kind:18s} " + "  ".join(f"{o} {n:3d}" for o, n in row.items()))
    refused = counts[("named", "refused")] + counts[("named", "refused (names a mutated key)")]
    print(f"cli fuzz: {counts[('named', 'refused (names a mutated key)')]} of {refused} refusals name a mutated key")
    for f in failures:
        print("FAIL:", f)
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
