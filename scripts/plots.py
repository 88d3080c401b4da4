#!/usr/bin/env python3
"""Figures of mskstab, drawn from the CSV/JSON files the C++ tool writes (never from its memory).

Usage: plots.py simulation DIR                 trajectory figures of one run in DIR
       plots.py study DIR LABEL=SUBDIR ...      overlays like the paper's Figs. 3-6
Run with Debian's /usr/bin/python3 (python3-matplotlib).
"""
import csv
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

COLORS = {"FB+FF": "tab:red", "FF": "tab:blue", "FB": "tab:green"}


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.split(" [")[0] for h in rows[0]]
    cols = {h: [] for h in header}
    for r in rows[1:]:
        for h, v in zip(header, r):
            cols[h].append(float(v) if v != "" else float("nan"))
    return cols


def read_run(d):
    with open(os.path.join(d, "summary.json")) as f:
        return read_csv(os.path.join(d, "trajectory.csv")), json.load(f)


def save(fig, path):
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def position_axes(axes, runs, xd):
    for ax, key, name in zip(axes, ("x", "y"), ("x", "y")):
        for label, (tr, _) in runs:
            ax.plot(tr["t"], tr[key], label=label, color=COLORS.get(label.split(" ")[0]))
        ax.axhline(xd[0 if key == "x" else 1], color="k", ls="--", lw=0.8, label="target")
        ax.set_xlabel("time [s]")
        ax.set_ylabel(f"{name} [m]")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=8)


def locus_axes(ax, runs, x0, xd):
    for label, (tr, _) in runs:
        ax.plot(tr["x"], tr["y"], label=label, color=COLORS.get(label.split(" ")[0]))
    ax.plot(*x0, "ko", label="start")
    ax.plot(*xd, "k*", ms=12, label="target")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def tension_axes(ax, tr, title):
    for i in range(1, 7):
        ax.plot(tr["t"], tr[f"alpha{i}"], label=f"$\\alpha_{i}$")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("muscle tension [N]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)


def simulation(d):
    tr, s = read_run(d)
    label = {"fbff": "FB+FF", "ff": "FF", "fb": "FB"}[s["controller"]]
    runs = [(label, (tr, s))]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    position_axes(axes, runs, s["x_d"])
    fig.suptitle(f"{label}: {s['status']}", fontsize=10)
    save(fig, os.path.join(d, "position.png"))
    fig, ax = plt.subplots(figsize=(5, 4.5))
    locus_axes(ax, runs, s["x0"], s["x_d"])
    save(fig, os.path.join(d, "locus.png"))
    fig, ax = plt.subplots(figsize=(6, 3.8))
    tension_axes(ax, tr, f"{label}: applied tensions")
    save(fig, os.path.join(d, "tensions.png"))


def study(d, pairs):
    runs = []
    for p in pairs:
        label, sub = p.split("=", 1)
        runs.append((label, read_run(os.path.join(d, sub))))
    table4 = [r for r in runs if "high" not in r[0]]
    high = [r for r in runs if "high" in r[0]]
    s0 = runs[0][1][1]
    fig, axes = plt.subplots(1, 2, figsize=(11, 3.8))
    position_axes(axes, table4, s0["x_d"])
    fig.suptitle("End-point position, Table IV gains (cf. Fig. 3)", fontsize=10)
    save(fig, os.path.join(d, "fig3_position.png"))
    fig, ax = plt.subplots(figsize=(5.5, 5))
    locus_axes(ax, table4, s0["x0"], s0["x_d"])
    ax.set_title("End-point loci (cf. Fig. 4)", fontsize=10)
    save(fig, os.path.join(d, "fig4_locus.png"))
    fig, axes = plt.subplots(1, len(table4), figsize=(5 * len(table4), 3.8), sharey=True)
    for ax, (label, (tr, _)) in zip(axes, table4):
        tension_axes(ax, tr, label)
    fig.suptitle("Applied muscle tensions (cf. Fig. 5)", fontsize=10)
    save(fig, os.path.join(d, "fig5_tensions.png"))
    if high:
        fig, axes = plt.subplots(1, len(high), figsize=(5.5 * len(high), 5))
        axes = axes if len(high) > 1 else [axes]
        for ax, run in zip(axes, high):
            locus_axes(ax, [run], s0["x0"], s0["x_d"])
            ax.set_title(f"{run[0]}: {run[1][1]['status']}", fontsize=10)
        fig.suptitle("High feedback gains (cf. Fig. 6)", fontsize=10)
        save(fig, os.path.join(d, "fig6_high_gain.png"))


def main(argv):
    if len(argv) < 2:
        print(__doc__)
        return 2
    cmd, args = argv[1], argv[2:]
    if cmd == "simulation":
        simulation(args[0])
    elif cmd == "study":
        study(args[0], args[1:])
    else:
        print(f"unknown figure command {cmd}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
