#!/usr/bin/env python3
"""Writes the notebooks (*.ipynb) from the cells below: the sources live here, reviewable as text.

    /usr/bin/python3 notebooks/make_notebooks.py      # rewrites notebooks/*.ipynb

`make demo` executes them into notebooks_out/notebooks/ (see the Makefile). MSKSTAB_NOTEBOOK_QUICK=1
shrinks grids and budgets (the test suite runs them that way).
"""
import json
import pathlib

HERE = pathlib.Path(__file__).resolve().parent

SETUP = """import os
import numpy as np
import matplotlib.pyplot as plt
import mskstab

QUICK = os.environ.get("MSKSTAB_NOTEBOOK_QUICK") == "1"  # coarse grids and budgets (the test suite)
print("mskstab", mskstab.__version__, "(quick)" if QUICK else "")"""

NOTEBOOKS = {
    "paper_figures": [
        ("md", """# The paper's simulations: FB+FF, FF and FB

The three controllers of Table IV on the paper's reaching task (Table III), with the camera delay
T = 0.3 s: end-point paths (like Fig. 3), the error over time (Figs. 4-5) and the muscle tensions
(Fig. 6). Every number comes from `mskstab.simulate`; nothing is read from files."""),
        ("code", SETUP),
        ("code", """runs = {kind: mskstab.simulate(controller=kind) for kind in ["fbff", "ff", "fb"]}
names = {"fbff": "FB+FF", "ff": "FF", "fb": "FB"}
for kind, run in runs.items():
    o = run.outcome
    ts = "not settled" if o.settling_time_1mm is None else f"{o.settling_time_1mm:.3f} s"
    print(f"{names[kind]:6s} {o.status:12s} t_s(1 mm) = {ts:12s} peak tension {o.peak_tension:6.1f} N, "
          f"final error {1e3 * o.final_error:.3f} mm")"""),
        ("code", """fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
for kind, run in runs.items():
    ax[0].plot(run.x[:, 0], run.x[:, 1], label=names[kind])
    ax[1].semilogy(run.t, np.linalg.norm(run.x - run.x_d, axis=1), label=names[kind])
x_d = runs["fbff"].x_d
ax[0].plot(*run.x[0], "ko", label="start")
ax[0].plot(*x_d, "k*", ms=12, label="target")
ax[0].set(xlabel="x [m]", ylabel="y [m]", title="end-point path", aspect="equal")
ax[1].axhline(1e-3, color="gray", ls=":", label="1 mm")
ax[1].set(xlabel="t [s]", ylabel="|x - x_d| [m]", title="distance to the target")
for a in ax:
    a.legend()
fig.tight_layout()"""),
        ("code", """fig, ax = plt.subplots(1, 3, figsize=(13, 3.8), sharey=True)
for a, (kind, run) in zip(ax, runs.items()):
    for i in range(6):
        a.plot(run.t, run.alpha[:, i], label=f"alpha{i + 1}")
    a.set(xlabel="t [s]", title=f"{names[kind]}: applied tensions")
ax[0].set_ylabel("tension [N]")
ax[-1].legend(ncol=2, fontsize=8)
fig.tight_layout()"""),
        ("code", """# Joint angles of the FB+FF run, and the model at the target (mskstab inspect).
model = mskstab.inspect()
print("theta_d [rad]:", model["theta_d"].round(4), "  v_d [N]:", model["v_d"].round(2))
print("K_ff [N m/rad]:\\n", model["K_ff"].round(3))
run = runs["fbff"]
plt.figure(figsize=(6, 3.2))
plt.plot(run.t, run.theta[:, 0], label="theta1")
plt.plot(run.t, run.theta[:, 1], label="theta2")
plt.axhline(model["theta_d"][0], color="C0", ls=":")
plt.axhline(model["theta_d"][1], color="C1", ls=":")
plt.xlabel("t [s]"); plt.ylabel("[rad]"); plt.legend(); plt.tight_layout()"""),
    ],
    "stability_chart": [
        ("md", """# A stability chart, and a simulation at a chosen gain point

The certified spectral abscissa of the linearised delayed loop over the gain plane (kp, kv) at the
configured delay (`mskstab.chart`), with the exact stability boundary (abscissa 0) and the region
where the paper's LK conditions (26)-(27) hold at the target. Then one gain point is chosen, its
roots and delay margin are certified (`mskstab.roots`) and the nonlinear arm is simulated there."""),
        ("code", SETUP),
        ("code", """n = 9 if QUICK else 41
charts = mskstab.chart(overrides=[f"analysis.chart_points={n}", "analysis.grid_spacing=0.02"])
g = charts.fbff["gains"]
print(charts.summary["fbff"])"""),
        ("code", """kp_point, kv_point = 20.0, 4.0   # the chosen gain point [N/m], [N s/m]
fig, ax = plt.subplots(figsize=(6.5, 5))
a = np.clip(g["spectral_abscissa"], -6, 2)
mesh = ax.pcolormesh(g["kp"], g["kv"], a, cmap="RdBu_r", vmin=-6, vmax=6, shading="nearest")
fig.colorbar(mesh, label="spectral abscissa [1/s]")
ax.contour(g["kp"], g["kv"], g["spectral_abscissa"], levels=[0], colors="k")
ax.contour(g["kp"], g["kv"], g["lk_target"].astype(float), levels=[0.5], colors="g", linestyles="--")
ax.plot(*charts.summary["fbff"]["configured_gains"].values(), "ws", ms=8, mec="k", label="paper (Table IV)")
ax.plot(kp_point, kv_point, "y*", ms=14, mec="k", label="chosen point")
ax.set(xlabel="kp [N/m]", ylabel="kv [N s/m]", title=f"FB+FF at T = {charts.summary['fbff']['delay']} s (black: exact boundary, green: LK)")
ax.legend(loc="upper right")
fig.tight_layout()"""),
        ("code", """point = [f"controller.fbff.kp=[{kp_point}, {kp_point}]", f"controller.fbff.kv=[{kv_point}, {kv_point}]"]
r = mskstab.roots(overrides=point)
print(f"linearisation {r.verdict}, spectral abscissa {r.spectral_abscissa:.3f} 1/s, delay margin",
      "none up to the scan" if r.delay_margin is None else f"{r.delay_margin:.3f} s")
print("stable delay intervals [s]:", r.stable_intervals.round(3).tolist())
plt.figure(figsize=(5, 4))
plt.plot(r.roots.real, r.roots.imag, "x")
plt.axvline(0, color="k", lw=0.8)
plt.xlabel("Re s [1/s]"); plt.ylabel("Im s [rad/s]"); plt.title("rightmost characteristic roots"); plt.tight_layout()"""),
        ("code", """run = mskstab.simulate(overrides=point + ["scenario.t_final=4"])
paper = mskstab.simulate(overrides=["scenario.t_final=4"])
print("chosen:", run.outcome)
print("paper: ", paper.outcome)
plt.figure(figsize=(6, 3.5))
plt.semilogy(run.t, np.linalg.norm(run.x - run.x_d, axis=1), label=f"kp = {kp_point}, kv = {kv_point}")
plt.semilogy(paper.t, np.linalg.norm(paper.x - paper.x_d, axis=1), label="paper's gains")
plt.xlabel("t [s]"); plt.ylabel("|x - x_d| [m]"); plt.legend(); plt.tight_layout()"""),
    ],
    "tuning_pareto": [
        ("md", """# Tuning the gains, and the front of settling time against peak tension

`mskstab.tune` searches (kp, kv, gamma) for the least simulated settling time t_s(1 mm) subject to
the no-clamp and decay-rate constraints; `mskstab.pareto` traces the front of t_s against the peak
tension by the epsilon-constraint method, beside the paper's FB+FF and FF points."""),
        ("code", SETUP),
        ("code", """budget = ["design.nlopt.max_evaluations=40", "design.nlopt.local_evaluations=20"] if QUICK else \\
         ["design.nlopt.max_evaluations=300", "design.nlopt.local_evaluations=100"]
t = mskstab.tune(overrides=budget)
best = t.summary["gains"]
print("best:", best)
# What the search reached (converged_locally, budget_exhausted, ...): a local result, never a proof of optimality.
print("solver:", t.summary["status"], "converged:", t.summary["converged"], f"({t.summary['termination']})")
print("paper gains re-simulated:", t.paper_outcome)
print("tuned gains re-simulated:", t.outcome)"""),
        ("code", """fig, ax = plt.subplots(figsize=(6, 3.5))
obj = t.history_objective
feasible = t.history_max_violation <= 1e-9
ax.plot(np.flatnonzero(feasible) + 1, obj[feasible], ".", ms=3, label="feasible evaluations")
ax.plot(np.arange(1, len(obj) + 1), np.minimum.accumulate(np.where(feasible, obj, np.inf)), "k-", label="best so far")
ax.set(xlabel="evaluation", ylabel="objective [1]", title="tuning history"); ax.legend(); fig.tight_layout()"""),
        ("code", """points = ["design.pareto_points=3", "design.nlopt.max_evaluations=30", "design.nlopt.local_evaluations=10"] if QUICK else \\
         ["design.pareto_points=6", "design.nlopt.max_evaluations=150", "design.nlopt.local_evaluations=60"]
front = mskstab.pareto(overrides=points)
ok = front.feasible
fig, ax = plt.subplots(figsize=(6, 4))
ax.plot(front.peak_tension[ok], front.settling_time_1mm[ok], "o-", label="front (feasible points)")
for name, o in [("paper FB+FF", front.paper_fbff), ("paper FF", front.paper_ff)]:
    if o.settling_time_1mm is not None:
        ax.plot(o.peak_tension, o.settling_time_1mm, "s", ms=9, label=name)
ax.set(xlabel="peak tension [N]", ylabel="t_s(1 mm) [s]", title="settling time against peak tension")
ax.legend(); fig.tight_layout()
print({k: v for k, v in front.summary.items() if k != "points"})"""),
    ],
}


def cell(kind, text):
    lines = text.splitlines(keepends=True)
    if kind == "md":
        return {"cell_type": "markdown", "metadata": {}, "source": lines}
    return {"cell_type": "code", "execution_count": None, "metadata": {}, "outputs": [], "source": lines}


def notebook(cells):
    return {
        "cells": [cell(k, t) for k, t in cells],
        "metadata": {
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python"},
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }


if __name__ == "__main__":
    for name, cells in NOTEBOOKS.items():
        nb = notebook(cells)
        for i, c in enumerate(nb["cells"]):
            c["id"] = f"{name}-{i}"
        (HERE / f"{name}.ipynb").write_text(json.dumps(nb, indent=1) + "\n")
        print("wrote", HERE / f"{name}.ipynb")
