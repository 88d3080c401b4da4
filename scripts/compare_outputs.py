#!/usr/bin/env python3
"""Compare two output trees of mskstab value by value (JSON and CSV), for refactors that must keep
the numbers.

    scripts/compare_outputs.py OLD_DIR NEW_DIR [--rtol 0] [--ignore KEY ...]

Every JSON value and CSV cell is compared: numbers equal within --rtol (default 0: identical to the
last digit), everything else identical. Timings (wall_time, time_per_simulation, runs_per_second, and the keys given
with --ignore) are skipped. Prints each difference with its file and path, then a summary; exits 1
when anything differs, or when a file exists on one side only.
"""
import argparse
import csv
import json
import math
import os
import sys

TIMINGS = {"wall_time", "time_per_simulation", "runs_per_second"}


def same_number(a, b, rtol):
    if a == b:
        return True
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return rtol > 0 and abs(a - b) <= rtol * max(abs(a), abs(b))


def compare_json(a, b, path, rtol, ignore, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if k in ignore:
                continue
            if k not in a or k not in b:
                out.append(f"{path}/{k}: only in {'new' if k in b else 'old'}")
                continue
            compare_json(a[k], b[k], f"{path}/{k}", rtol, ignore, out)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: length {len(a)} -> {len(b)}")
        for i, (x, y) in enumerate(zip(a, b)):
            compare_json(x, y, f"{path}[{i}]", rtol, ignore, out)
    elif isinstance(a, (int, float)) and isinstance(b, (int, float)) and not isinstance(a, bool) and not isinstance(b, bool):
        if not same_number(float(a), float(b), rtol):
            out.append(f"{path}: {a!r} -> {b!r}")
    elif a != b:
        out.append(f"{path}: {a!r} -> {b!r}")


def compare_csv(fa, fb, rtol, out):
    with open(fa, newline="") as f:
        ra = list(csv.reader(f))
    with open(fb, newline="") as f:
        rb = list(csv.reader(f))
    if ra[:1] != rb[:1]:
        out.append(f"header {ra[:1]} -> {rb[:1]}")
        return
    if len(ra) != len(rb):
        out.append(f"rows {len(ra) - 1} -> {len(rb) - 1}")
    header = ra[0]
    for i, (x, y) in enumerate(zip(ra[1:], rb[1:]), start=1):
        for h, u, v in zip(header, x, y):
            if u == v:
                continue
            try:
                if same_number(float(u), float(v), rtol):
                    continue
            except ValueError:
                pass
            out.append(f"row {i} {h}: {u} -> {v}")


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("old")
    p.add_argument("new")
    p.add_argument("--rtol", type=float, default=0.0)
    p.add_argument("--ignore", nargs="*", default=[])
    p.add_argument("--max-lines", type=int, default=20, help="differences printed per file")
    args = p.parse_args()
    ignore = TIMINGS | set(args.ignore)
    files = set()
    for root in (args.old, args.new):
        for d, _, names in os.walk(root):
            for n in names:
                if n.endswith((".json", ".csv")):
                    files.add(os.path.relpath(os.path.join(d, n), root))
    total, differing = 0, 0
    for rel in sorted(files):
        fa, fb = os.path.join(args.old, rel), os.path.join(args.new, rel)
        if not (os.path.exists(fa) and os.path.exists(fb)):
            print(f"{rel}: only in {'new' if os.path.exists(fb) else 'old'}")
            differing += 1
            continue
        out = []
        if rel.endswith(".json"):
            with open(fa) as f:
                a = json.load(f)
            with open(fb) as f:
                b = json.load(f)
            compare_json(a, b, "", args.rtol, ignore, out)
        else:
            compare_csv(fa, fb, args.rtol, out)
        total += 1
        if out:
            differing += 1
            print(f"{rel}: {len(out)} difference(s)")
            for line in out[: args.max_lines]:
                print(f"    {line}")
    print(f"compared {total} files: {differing} differ")
    return 1 if differing else 0


if __name__ == "__main__":
    sys.exit(main())
