#!/usr/bin/env python3
"""The refined convergence map against the full fine grid, cell for cell (issue 24).

For each controller and delay, runs `mskstab basin` twice, once with the configured refinement and
once on the uniform grid of basin.min_spacing (every node simulated), and compares each cell's
verdict (`convergence`) and, where the map states it, whether it settled by t_final. Prints one Markdown table row per case and the
simulations and time of both maps; exits 1 if any cell differs.

  scripts/map_against_grid.py --mskstab build/release/apps/mskstab --delays 0 0.1 0.3 \
      --controllers fbff fb [--set basin.grid_spacing=0.04 ...] [--out DIR]
"""
import argparse
import csv
import json
import os
import subprocess
import sys
import tempfile


def cells(path):
    with open(path, newline="") as f:
        return {(r["x [m]"], r["y [m]"]): (r["convergence"], r["status_at_t_final"], r["simulated [1]"])
                for r in csv.DictReader(f) if r["map"] == "sweep"}


def run(mskstab, out, controller, delay, extra):
    cmd = [mskstab, "basin", "--no-figures", "--controller", controller, "--set", "basin.delay_points=0",
           "--set", f"controller.delay={delay}", "--out", out] + [a for s in extra for a in ("--set", s)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(os.path.join(out, "summary.json")) as f:
        s = json.load(f)
    return cells(os.path.join(out, "basin.csv")), s


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--mskstab", default="build/release/apps/mskstab")
    p.add_argument("--delays", nargs="+", default=["0", "0.1", "0.3", "0.45", "0.5", "0.7"])
    p.add_argument("--controllers", nargs="+", default=["fbff", "fb"])
    p.add_argument("--set", action="append", default=[], help="extra --set for both maps")
    p.add_argument("--out", help="keep the maps here (default: a temporary directory)")
    a = p.parse_args()
    root = a.out or tempfile.mkdtemp(prefix="map_against_grid-")
    spacing = None
    for s in a.set:
        if s.startswith("basin.min_spacing="):
            spacing = s.split("=", 1)[1]
    fine = [f"basin.grid_spacing={spacing or 0.005}", f"basin.min_spacing={spacing or 0.005}"]
    print("| controller | T [s] | cells | not converged (map / grid) | not settled by t_f (map, where inferred / grid) | cells "
          "that differ | map: simulated, runs, inferred, check samples (wrong), time [s] | grid: runs, time [s] |")
    print("|---|---|---|---|---|---|---|---|")
    differ_total = 0
    for c in a.controllers:
        for T in a.delays:
            m, sm = run(a.mskstab, os.path.join(root, f"map_{c}_{T}"), c, T, a.set)
            g, sg = run(a.mskstab, os.path.join(root, f"grid_{c}_{T}"), c, T, a.set + fine)
            assert m.keys() == g.keys(), "the two maps have different nodes"
            differ = [k for k in m if m[k][0] != g[k][0] or (m[k][1] != "not inferred" and
                                                            (m[k][1] == "settled") != (g[k][1] == "settled"))]
            differ_total += len(differ)
            mm, gm = sm["maps"][0], sg["maps"][0]
            nc = lambda cs: sum(1 for v in cs.values() if v[0] not in ("converged", "slow"))
            ns = lambda cs: sum(1 for v in cs.values() if v[1] not in ("settled", "not inferred"))
            print(f"| {c} | {T} | {len(m)} | {nc(m)} / {nc(g)} | {ns(m)} / {ns(g)} | {len(differ)} | "
                  f"{mm['simulations']}, {mm['runs']}, {mm['inferred']}, {mm['inference_check']['samples']} "
                  f"({mm['inference_check']['disagreements']}), {sm['wall_time']['total']:.2f} | "
                  f"{gm['runs']}, {sg['wall_time']['total']:.2f} |", flush=True)
            for k in differ[:10]:
                print(f"  differs at {k}: map {m[k]}, grid {g[k]}", file=sys.stderr)
    sys.exit(1 if differ_total else 0)


if __name__ == "__main__":
    main()
