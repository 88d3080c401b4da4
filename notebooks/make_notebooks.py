#!/usr/bin/env python3
"""Writes the notebooks (*.ipynb) from the cells below: the sources live here, reviewable as text.

    /usr/bin/python3 notebooks/make_notebooks.py      # rewrites notebooks/*.ipynb

`make demo` executes them into notebooks_out/notebooks/ (see the Makefile). Each notebook's first
code cell holds the sizes of its grids and budgets; it is collapsed (Jupyter's source_hidden) and
tagged "parameters". MSKSTAB_NOTEBOOK_QUICK=1 makes them small (the test suite runs them that way).
"""
import json
import pathlib

HERE = pathlib.Path(__file__).resolve().parent


def sizes(full, quick):
    """The hidden first cell: imports, and the sizes of the grids and budgets (quick for the tests)."""
    def literal(d):
        return "{" + ", ".join(f"{k!r}: {v!r}" for k, v in d.items()) + "}"
    return f"""# Set-up (collapsed): imports, and the sizes of this notebook's grids and budgets. The test suite
# runs the notebooks with MSKSTAB_NOTEBOOK_QUICK=1, which makes them coarse and fast.
import os
import numpy as np
import matplotlib.pyplot as plt
import mskstab
from mskstab import plotting

plt.rcParams.update({{"figure.dpi": 110, "savefig.dpi": 300}})
size = {literal(quick)} if os.environ.get("MSKSTAB_NOTEBOOK_QUICK") == "1" else {literal(full)}
print("mskstab", mskstab.__version__)"""


NOTEBOOKS = {
    "paper_figures": [
        ("md", """# The paper's simulations: Figs. 3-6

Matsutani et al. reach from x_0 = (0.2, 0.4) m to x_d = (-0.2, 0.2) m (Table III) with a camera
delay T = 0.3 s, under three controllers (Table IV): FB+FF (feedback plus the feedforward internal
force), FF (feedforward only) and FB (feedback only). This notebook runs them with `mskstab.simulate`
and draws the paper's four figures from the results in memory. The model is the paper's with the
corrections of `docs/model.md` (muscle 5's length, centres of mass, the tension clamp)."""),
        ("code", sizes({}, {})),
        ("md", """## The three runs

`simulate` returns a `Simulation`: the trajectory sampled every 10 ms (`t`, `x`, `theta`, `alpha`,
with shapes and units in `help(mskstab.Simulation)`) and its `outcome`. An unstable loop is a result,
not an error: FB's status says how it ended."""),
        ("code", """runs = {kind: mskstab.simulate(controller=kind) for kind in ["fbff", "ff", "fb"]}
for kind, run in runs.items():
    print(f"{plotting.CONTROLLERS[kind]:6s}", run.outcome)"""),
        ("md", """## Fig. 3: the end point over time

FB+FF and FF reach the target within about 1.5 s; FB, whose gains (Kp = 80 I, Kv = 10 I) are high
for a 0.3 s delay, oscillates and does not settle."""),
        ("code", """fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), layout="constrained")
for run in runs.values():
    plotting.position(run, axes=axes)
axes[0].legend()
fig.suptitle("Fig. 3: end-point position over time (Table IV gains, T = 0.3 s)");"""),
        ("md", """## Fig. 4: the loci in the plane"""),
        ("code", """fig, ax = plt.subplots(figsize=(5.5, 5), layout="constrained")
for run in runs.values():
    plotting.path(run, ax=ax)
ax.legend()
ax.set_title("Fig. 4: loci of the end point");"""),
        ("md", """## Fig. 5: the muscle tensions

The paper's point: FF needs much more tension than FB+FF for the same motion (its internal force
gamma = 350 N against 200 N). With the corrected muscle 5 the ratio of the peaks comes out below the
paper's "almost twice" (the study's `report.md` gives the numbers)."""),
        ("code", """fig, axes = plt.subplots(1, 3, figsize=(13, 3.6), sharey=True, layout="constrained")
for ax, run in zip(axes, runs.values()):
    plotting.tensions(run, ax=ax)
fig.suptitle("Fig. 5: applied muscle tensions")
peaks = {plotting.CONTROLLERS[k]: r.outcome.peak_tension for k, r in runs.items()}
print("peak tensions [N]:", {k: round(v, 1) for k, v in peaks.items()}, " FF / FB+FF =",
      round(peaks["FF"] / peaks["FB+FF"], 2))"""),
        ("md", """## Fig. 6: high feedback gains

Table V is illegible beyond "Kp = 100 I"; `docs/model.md` reconstructs it as Kp = 100 I, Kv = 10 I
(gamma = 200 N for FB+FF). With those gains the linearisation at the target has roots in the right
half plane for FB+FF as well as FB (the next cell certifies it), so neither converges: the paper's
claim that the feedforward rescues high gains does not hold for this reconstruction. The paths are
sampled every millisecond, so that the figure shows them and not chords of them."""),
        ("code", """high = {"fbff": ["controller.fbff.kp=100", "controller.fbff.kv=10", "controller.fbff.gamma=200"],
        "fb": ["controller.fb.kp=100", "controller.fb.kv=10"]}
fig, axes = plt.subplots(1, 2, figsize=(10, 4.6), layout="constrained")
for ax, (kind, overrides) in zip(axes, high.items()):
    run = mskstab.simulate(overrides=overrides, controller=kind, sample=0.001)
    roots = mskstab.roots(run.config)
    plotting.path(run, ax=ax)
    ax.set_title(f"{plotting.CONTROLLERS[kind]}: {plotting.outcome_text(run.outcome)}\\n"
                 f"linearisation {roots.verdict}, spectral abscissa {roots.spectral_abscissa:.2f} 1/s", fontsize=9)
fig.suptitle("Fig. 6: end-point loci with high feedback gains (Table V as reconstructed)");"""),
    ],
    "stability_chart": [
        ("md", """# Exact stability of the linearised loop: roots over the delay, charts over the gains

Near the target at rest the clamp is inactive (v_d > 0) and the closed loop is a linear delay
system, M e'' + D e' + K_ff e + J^T (Kv e'(t - T) + Kp e(t - T)) J = 0 (`docs/model.md`, "Local
exact stability"). `mskstab.roots` finds its rightmost characteristic roots with a certificate: an
argument-principle count over a region proves that no root is missed, so a verdict ("stable",
"unstable") is only given when it is proven, and "undecided" otherwise (`docs/numerics.md`)."""),
        ("code", sizes({"chart_points": 41, "delays": 40}, {"chart_points": 9, "delays": 6})),
        ("md", """## The roots at the paper's gains, and the delay margin

The delay margin is the smallest delay at which a root crosses the imaginary axis; the stable
delay intervals list every interval of T in which the loop is stable (a loop can regain stability at
larger delays)."""),
        ("code", """r = mskstab.roots()
print(r)
print("stable delay intervals [s]:", r.stable_intervals.round(3).tolist())
fig, ax = plt.subplots(figsize=(5, 4), layout="constrained")
ax.plot(r.roots.real, r.roots.imag, "x")
ax.axvline(0, color="k", lw=0.8)
ax.set(xlabel="Re s [1/s]", ylabel="Im s [rad/s]", title="rightmost characteristic roots, T = 0.3 s");"""),
        ("md", """## The spectral abscissa over the delay

The rightmost root's real part is the decay rate of the linearised loop: negative is stable. Here it
is computed at each delay for FB+FF and FB at their Table IV gains."""),
        ("code", """delays = np.linspace(0.02, 1.2, size["delays"])
fig, ax = plt.subplots(figsize=(6.4, 3.8), layout="constrained")
for kind in ["fbff", "fb"]:
    abscissa = [mskstab.roots(controller=kind, delay=T).spectral_abscissa for T in delays]
    ax.plot(delays, abscissa, "o-", ms=3, label=plotting.CONTROLLERS[kind])
ax.axhline(0, color="k", lw=0.8)
ax.axvline(0.3, color="0.5", ls=":", label="the paper's T = 0.3 s")
ax.set(xlabel="delay T [s]", ylabel="spectral abscissa [1/s]", title="decay rate of the linearised loop")
ax.legend();"""),
        ("md", """## The gain chart, with the LK conditions

`mskstab.chart` certifies the abscissa over a grid of (kp, kv) at the configured delay and over
(T, kp). The black line is the exact stability boundary; inside the green dashed line the paper's
sufficient conditions (26)-(27) hold at the target. The gap between the two is how conservative the
LK conditions are."""),
        ("code", """charts = mskstab.chart(overrides=[f"analysis.chart_points={size['chart_points']}"])
print({k: charts.summary["fbff"][k] for k in ("fraction_exactly_stable", "fraction_lk_at_target", "undecided_cells")})
fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
plotting.chart(charts, "fbff", "gains", ax=axes[0])
plotting.chart(charts, "fbff", "delays", ax=axes[1])
g = charts.summary["fbff"]["configured_gains"]
axes[0].plot(g["kp"], g["kv"], "y*", ms=13, mec="k", label="paper (Table IV)")
axes[0].legend(loc="upper right");"""),
        ("md", """## A point of the chart, simulated

Choose a gain pair from the chart; its certified verdict says what the nonlinear arm does near the
target. The simulation starts far from it, where the linearisation says nothing: the convergence
regions notebook maps that."""),
        ("code", """kp, kv = 20.0, 4.0
print("roots:", mskstab.roots(kp=kp, kv=kv))
fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
for label, run in [(f"kp = {kp:g}, kv = {kv:g}", mskstab.simulate(kp=kp, kv=kv, t_final=4)),
                   ("paper's gains", mskstab.simulate(t_final=4))]:
    ax.semilogy(run.t, np.linalg.norm(run.x - run.x_d, axis=1), label=f"{label}: {plotting.outcome_text(run.outcome)}")
ax.axhline(1e-3, color="0.5", ls=":")
ax.set(xlabel="time [s]", ylabel="|x - x_d| [m]"); ax.legend(fontsize=8);"""),
    ],
    "lk_maps": [
        ("md", """# The paper's Lyapunov-Krasovskii conditions over the workspace

The Appendix proves convergence (to a ball) when (26) and (27) hold; `mskstab.lk_map` evaluates
them literally at every point of a workspace grid, with delta = min(c26, c27), eta and the
ultimate-bound ratio eta/delta, and the largest delay the conditions allow (`docs/model.md`,
"Lyapunov-Krasovskii conditions"). With equal diagonal gains (27) reduces to T < 1 s, the paper's
result."""),
        ("code", sizes({"spacing": 0.005}, {"spacing": 0.02})),
        ("code", """lk = mskstab.lk_map(overrides=[f"analysis.grid_spacing={size['spacing']}"])
print(lk)"""),
        ("md", """## Where (26)-(27) hold

`lk.grid(name)` gives any per-point array on its grid, (ny, nx) with NaN outside the workspace and in
the singular band, ready for `pcolormesh` or `contour`. Blue: the condition holds (positive); the
black line is its zero."""),
        ("code", """fig, axes = plt.subplots(1, 3, figsize=(15, 4.4), layout="constrained")
for ax, name in zip(axes, ["c26", "c27", "delta"]):
    plotting.lk_map(lk, name, ax=ax)
    ax.plot(*lk.summary["x_d"], "w*", ms=12, mec="k")
    ax.set_title(f"{name} at T = {lk.summary['delay']:g} s")"""),
        ("md", """## The largest delay the conditions allow, and the exact margin

The LK conditions are sufficient, not necessary. At the target, compare the largest T they allow
with the exact delay margin of the linearisation (certified roots)."""),
        ("code", """g = lk.grid("max_delay")
fig, ax = plt.subplots(figsize=(6, 4.8), layout="constrained")
mesh = ax.pcolormesh(g.x, g.y, np.where(np.isfinite(g.values), g.values, np.nan), shading="nearest")
fig.colorbar(mesh, ax=ax, label="largest T allowed by (26)-(27) [s]")
ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal")
roots = mskstab.roots()
margin = roots.summary["delay_margin"]
exact = (f"{margin:.3f} s" if margin is not None else
         f"none: stable for every T up to {roots.summary['delay_scan_certified_up_to']:g} s")
largest = float(np.nanmax(lk.max_delay[np.isfinite(lk.max_delay)]))
print(f"exact delay margin at the target: {exact}; the largest T that (26)-(27) allow anywhere: {largest:.3f} s")"""),
        ("md", """## As a table

With pandas installed, every result has `to_dataframe()`."""),
        ("code", """try:
    df = lk.to_dataframe()
    print(df.describe().loc[["mean", "min", "max"], ["c26", "c27", "delta", "max_delay"]])
except ImportError as e:
    print(e)"""),
    ],
    "convergence_regions": [
        ("md", """# Convergence regions of the nonlinear arm

The linearisation speaks for a neighbourhood of the target only. `mskstab.basin` simulates the
nonlinear, delayed, clamped arm from every start of a workspace grid to the target and gives each
start a verdict that does not hang on the simulated horizon: converged (in the settling band with
evidence of decay), slow (converging, but in the band only after t_f) or not converged (and why),
refining the grid where neighbouring verdicts differ (`docs/numerics.md`, "Convergence regions").
Over a sweep of delays it finds the regional delay margin: the largest T at which every start
converges."""),
        ("code", sizes({"grid": 0.02, "min": 0.01, "sweep_grid": 0.04, "sweep_min": 0.02, "delays": 6, "fb_grid": 0.04},
                       {"grid": 0.08, "min": 0.08, "sweep_grid": 0.08, "sweep_min": 0.08, "delays": 3, "fb_grid": 0.08})),
        ("code", """grid = [f"basin.grid_spacing={size['grid']}", f"basin.min_spacing={size['min']}"]
b = mskstab.basin(overrides=grid + ["basin.delay_points=0"])
print(b)
print(b.summary["maps"][0]["convergence"])"""),
        ("md", """## The map at the paper's delay

Colours are the verdicts; the circle is the largest disc around the target inside which every start
converges. `b.grid("settling_time_1mm")` gives the settling times on the same grid."""),
        ("code", """fig, axes = plt.subplots(1, 2, figsize=(11, 4.6), layout="constrained")
plotting.basin_map(b, ax=axes[0])
g = b.grid("settling_time_1mm")
mesh = axes[1].pcolormesh(g.x, g.y, g.values, shading="nearest", cmap="viridis")
fig.colorbar(mesh, ax=axes[1], label="t_s(1 mm) [s]")
axes[1].set(xlabel="x [m]", ylabel="y [m]", aspect="equal", title="settling time to 1 mm");"""),
        ("md", """## Over the delay: the regional delay margin

A sweep of delays (`basin.delay_range`, `basin.delay_points`), then a bisection between the last
delay at which every start converges and the next. When every delay of the sweep has all starts
converge, the margin is only a lower bound, and the summary says so (`lower_bound_only`). The
linearisation at the target is stable for every T up to 3 s at these gains, so the sweep goes that
far; as T grows, ever more starts are only "slow" (they reach the band after t_f), then some stop
converging at all. This sweep is on a coarser grid, to keep it to seconds."""),
        ("code", """sweep = mskstab.basin(overrides=[f"basin.grid_spacing={size['sweep_grid']}", f"basin.min_spacing={size['sweep_min']}",
                                 f"basin.delay_points={size['delays']}", "basin.delay_range=[0.5, 3.0]"])
print(sweep)
print({k: sweep.summary["regional_delay_margin"][k] for k in ("value", "lower_bound_only", "non_monotone", "ended_by_delay")})
fig, axes = plt.subplots(1, 2, figsize=(11, 4.4), layout="constrained")
plotting.delay_sweep(sweep, ax=axes[0])
plotting.basin_map(sweep, map=len(sweep.maps) - 1, ax=axes[1]);"""),
        ("md", """## FB against FB+FF

Without the feedforward (FB at its Table IV gains), the loop is unstable at T = 0.3 s and no start
converges; the map shows it, and the same call reports it rather than failing."""),
        ("code", """coarse = [f"basin.grid_spacing={size['fb_grid']}", f"basin.min_spacing={size['fb_grid']}"]
fb = mskstab.basin(overrides=coarse + ["basin.delay_points=0"], controller="fb")
print(fb)
plotting.basin_map(fb);"""),
    ],
    "tuning_pareto": [
        ("md", """# Tuning the gains, and the front of settling time against peak tension

`mskstab.tune` searches (kp, kv, gamma) for the least simulated settling time t_s(1 mm) subject to
the no-clamp and decay-rate constraints (a global stage, then a local polish; `docs/numerics.md`,
"Gain design"). No solver here proves a global optimum: the result's `status` says what was reached
(`converged_locally`, `budget_exhausted`, ...) and `converged` says whether the last stage met its
convergence test."""),
        ("code", sizes({"evaluations": 1500, "local": 300, "points": 6, "front_evaluations": 1500, "front_local": 300},
                       {"evaluations": 40, "local": 20, "points": 3, "front_evaluations": 30, "front_local": 10})),
        ("code", """budget = [f"design.nlopt.max_evaluations={size['evaluations']}", f"design.nlopt.local_evaluations={size['local']}"]
t = mskstab.tune(overrides=budget)
print(t)
print("the paper's gains:", t.paper_outcome)
print("the tuned gains:  ", t.outcome)"""),
        ("md", """Without a bound on the peak tension (`design.peak_max` is unset by default) the fastest gains buy
speed with tension: gamma goes to its upper bound (`design.gamma_range`) and the peak tension far above
the paper's 239 N. `mskstab.tune(overrides=["design.peak_max=240"])` asks for the fastest gains
within the paper's tension; the front below does that for a range of bounds."""),
        ("md", """## The search's history

Each dot is one simulated evaluation; the line is the best feasible objective so far."""),
        ("code", """fig, ax = plt.subplots(figsize=(6, 3.5), layout="constrained")
obj = t.history_objective
feasible = t.history_max_violation <= 1e-9
ax.plot(np.flatnonzero(feasible) + 1, obj[feasible], ".", ms=3, label="feasible evaluations")
ax.plot(np.arange(1, len(obj) + 1), np.minimum.accumulate(np.where(feasible, obj, np.inf)), "k-", label="best so far")
ax.set(xlabel="evaluation", ylabel="objective [1]", yscale="log", title=f"tuning: {t.summary['status']}")
ax.legend();"""),
        ("md", """## The Pareto front

One tuning per bound P_max on the peak tension (the epsilon-constraint method). Each point says what
its solver reached: filled points converged locally, hollow ones stopped short of it (budget, round-off),
and a cross marks a point whose peak tension stays far below its bound (that bound does not bind,
so the point is the front's only if a lower bound gives it too)."""),
        ("code", """front = mskstab.pareto(overrides=[f"design.pareto_points={size['points']}",
                                     f"design.nlopt.max_evaluations={size['front_evaluations']}",
                                     f"design.nlopt.local_evaluations={size['front_local']}"])
print(front)
ax = plotting.pareto(front)
ax.plot(t.outcome.peak_tension, t.outcome.settling_time_1mm, "gD", ms=8, label="tuned without a tension bound")
ax.legend(fontsize=8);
try:
    print(front.to_dataframe()[["peak_max", "peak_tension", "settling_time_1mm", "status", "bound_active"]])
except ImportError as e:
    print(e)"""),
    ],
}


def cell(kind, text, hidden=False):
    lines = text.splitlines(keepends=True)
    if kind == "md":
        return {"cell_type": "markdown", "metadata": {}, "source": lines}
    metadata = {"jupyter": {"source_hidden": True}, "tags": ["parameters"]} if hidden else {}
    return {"cell_type": "code", "execution_count": None, "metadata": metadata, "outputs": [], "source": lines}


def notebook(cells):
    out, first_code = [], True
    for k, t in cells:
        out.append(cell(k, t, hidden=k == "code" and first_code))
        first_code = first_code and k != "code"
    return {
        "cells": out,
        "metadata": {
            "kernelspec": {"display_name": "Python 3", "language": "python", "name": "python3"},
            "language_info": {"name": "python"},
        },
        "nbformat": 4,
        "nbformat_minor": 5,
    }


if __name__ == "__main__":
    for old in HERE.glob("*.ipynb"):
        if old.stem not in NOTEBOOKS:
            old.unlink()
    for name, cells in NOTEBOOKS.items():
        nb = notebook(cells)
        for i, c in enumerate(nb["cells"]):
            c["id"] = f"{name}-{i}"
        (HERE / f"{name}.ipynb").write_text(json.dumps(nb, indent=1) + "\n")
        print("wrote", HERE / f"{name}.ipynb")
