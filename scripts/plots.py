#!/usr/bin/env python3
"""Figures of mskstab, drawn from the CSV/JSON files the C++ tool writes (never from its memory).

Usage: plots.py [--formats png,pdf,svg] [--dpi N] COMMAND ...
       plots.py simulation DIR                 trajectory figures of one run in DIR
       plots.py study DIR LABEL=SUBDIR ...      overlays like the paper's Figs. 3-6
       plots.py lk_map|charts|roots|potential|potential_map|convergence|pareto|basin|design_force DIR
Every figure is written in each of the formats (default png) at the resolution given (default
130 dpi, which PDF and SVG use for their raster parts only). Run with Debian's /usr/bin/python3
(python3-matplotlib).
"""
import csv
import json
import os
import sys

# Exit statuses the C++ side reads (io::plot): 4 = matplotlib (or numpy) is missing, so the figures
# are skipped with a warning; 3 = a figure could not be written (a full disk, a file-size limit), and
# the line "plots.py: cannot write<TAB>FILE<TAB>REASON" names it. Any other failure is 1.
MISSING, UNWRITABLE = 4, 3
try:
    import matplotlib
    import matplotlib.ticker

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError as e:
    print(f"plots.py: matplotlib is missing ({e})", file=sys.stderr)
    sys.exit(MISSING)

import figure_style as style  # beside this script: what mskstab.plotting's figures share with these
from figure_style import COLORS, CONTROLLERS, VERDICT_COLORS, VERDICTS


def number(v):
    """A CSV cell: a float (empty = NaN) or, for text columns such as status, the text."""
    if v == "":
        return float("nan")
    try:
        return float(v)
    except ValueError:
        return v


def read_csv(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    header = [h.split(" [")[0] for h in rows[0]]
    cols = {h: [] for h in header}
    for r in rows[1:]:
        for h, v in zip(header, r):
            cols[h].append(number(v))
    return cols


def read_run(d):
    with open(os.path.join(d, "summary.json")) as f:
        return read_csv(os.path.join(d, "trajectory.csv")), json.load(f)


# The formats and resolution of every figure (main() sets them from --formats and --dpi).
OUTPUT = {"formats": ["png"], "dpi": 130}
FORMATS = ("png", "pdf", "svg")


def savefig(fig, path, **options):
    """Writes the figure in each format (path's extension replaced), or ends the script naming the
    file it could not write."""
    stem = os.path.splitext(path)[0]
    for fmt in OUTPUT["formats"]:
        target = f"{stem}.{fmt}"
        try:
            fig.savefig(target, dpi=OUTPUT["dpi"], **options)
        except OSError as e:
            print(f"plots.py: cannot write\t{target}\t{e.strerror or e}", file=sys.stderr)
            sys.exit(UNWRITABLE)


def save(fig, path):
    fig.tight_layout()
    savefig(fig, path)
    plt.close(fig)


def save_figure(fig, path):
    """A figure whose layout is its own (constrained layout or a legend outside the axes)."""
    savefig(fig, path, bbox_inches="tight")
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
    i = 1
    while f"alpha{i}" in tr:  # six muscles for the paper's arm, m for another
        ax.plot(tr["t"], tr[f"alpha{i}"], label=f"$\\alpha_{{{i}}}$")
        i += 1
    ax.set_xlabel("time [s]")
    ax.set_ylabel("muscle tension [N]")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, ncol=3)


def outcome_text(s):
    """A run's status in words, from its summary.json."""
    return style.outcome_text(s["status"], s.get("settling_time_1mm"), s.get("t_end"),
                              s.get("config", {}).get("scenario", {}).get("t_final"))


def simulation(d):
    tr, s = read_run(d)
    label = CONTROLLERS[s["controller"]]
    runs = [(label, (tr, s))]
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    position_axes(axes, runs, s["x_d"])
    fig.suptitle(f"{label}: {outcome_text(s)}", fontsize=10)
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
    fig.suptitle("End-point position over time, Table IV gains (cf. Fig. 3)", fontsize=10)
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
            ax.set_title(f"{run[0]}: {outcome_text(run[1][1])}", fontsize=10)
        fig.suptitle("End-point loci with high feedback gains (cf. Fig. 6)", fontsize=10)
        save(fig, os.path.join(d, "fig6_high_gain.png"))


def grid_image(xs, ys, vals):
    """Scattered values on a regular grid -> (X edges, Y edges, 2-D array with NaN gaps)."""
    import numpy as np

    ux, uy = np.unique(np.round(xs, 9)), np.unique(np.round(ys, 9))
    img = np.full((len(uy), len(ux)), np.nan)
    ix = np.searchsorted(ux, np.round(xs, 9))
    iy = np.searchsorted(uy, np.round(ys, 9))
    img[iy, ix] = vals
    return ux, uy, img


def mark_ends(ax, s):
    ax.plot(*s["x0"], "ko", ms=7, label="start $x_0$")
    ax.plot(*s["x_d"], "w*", ms=14, mec="k", label="target $x_d$")


def lk_map(d):
    import numpy as np

    t = read_csv(os.path.join(d, "lk_map.csv"))
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    x, y = np.array(t["x"]), np.array(t["y"])
    for key, title, fname, log in (("c26", "condition (26): $c_{26}$ [N/m]", "lk_c26.png", False),
                                   ("eta_over_delta", r"ultimate-bound ratio $\eta/\delta$ (where $\delta > 0$)", "lk_eta_over_delta.png", True),
                                   ("max_delay", "largest admissible delay by (26)-(27) [s]", "lk_max_delay.png", False)):
        v = np.array(t[key])
        ux, uy, img = grid_image(x, y, v)
        fig, ax = plt.subplots(figsize=(6.4, 5.4))
        data = np.log10(img) if log else img
        if key == "c26":
            lim = np.nanmax(np.abs(img))
            m = ax.pcolormesh(ux, uy, img, shading="nearest", cmap="RdBu", vmin=-lim, vmax=lim)
        else:
            m = ax.pcolormesh(ux, uy, data, shading="nearest", cmap="viridis")
        cb = fig.colorbar(m, ax=ax)
        cb.set_label({"c26": "$c_{26}$ [N/m]", "eta_over_delta": r"$\log_{10}(\eta/\delta)$",
                      "max_delay": "largest admissible T [s]"}[key])
        if key in ("c26",):  # the boundary of (26): c26 > 0 holds on the blue side
            ax.contour(ux, uy, img, levels=[0], colors="k", linewidths=1.2)
            ax.plot([], [], "k-", lw=1.2, label="$c_{26} = 0$: (26) holds on the blue side")
        if key == "max_delay":
            ax.contour(ux, uy, img, levels=[s["delay"]], colors="r", linewidths=1.2)
            ax.plot([], [], "r-", lw=1.2, label=f"admissible T = configured T = {s['delay']:g} s")
        mark_ends(ax, s)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        g = s["gains"]
        ax.set_title(f"{title}\nKp = {g['Kp'][0]:g} I, Kv = {g['Kv'][0]:g} I, T = {s['delay']:g} s", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
        save(fig, os.path.join(d, fname))
    g = read_csv(os.path.join(d, "lk_gains.csv"))
    ux, uy, target = grid_image(np.array(g["kp"]), np.array(g["kv"]), np.array(g["lk_target"]) + np.array(g["lk_workspace"]))
    fig, ax = plt.subplots(figsize=(6, 4.8))
    ax.pcolormesh(ux, uy, target, shading="nearest", cmap="Greens", vmin=0, vmax=2)
    ax.contour(ux, uy, target, levels=[0.5, 1.5], colors=["g", "k"], linewidths=1.2)
    ax.plot(s["gains"]["Kp"][0], s["gains"]["Kv"][0], "r*", ms=12, label="configured gains")
    ax.set_xlabel("kp [N/m]  (Kp = kp I)")
    ax.set_ylabel("kv [N s/m]  (Kv = kv I)")
    ax.set_title(f"LK-admissible gains at T = {s['delay']:g} s: light = at the target, dark = whole workspace", fontsize=9)
    ax.legend(fontsize=8)
    save(fig, os.path.join(d, "lk_gains.png"))


def charts(d):
    import numpy as np

    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    for kind, label in (("fbff", "FB+FF"), ("fb", "FB")):
        info = s[kind]
        for chart, xl, yl in (("gains", "kp [N/m]", "kv [N s/m]"), ("delay", "T [s]", "kp [N/m]")):
            t = read_csv(os.path.join(d, f"chart_{chart}_{kind}.csv"))
            keys = list(t.keys())
            xs, ys = np.array(t[keys[0]]), np.array(t[keys[1]])
            ux, uy, sa = grid_image(xs, ys, np.array(t["spectral_abscissa"]))
            # No LK columns on an arm of n != 2 joints ((26)-(27) are derived for two).
            lk = grid_image(xs, ys, np.array(t["lk_target"]))[2] if "lk_target" in t else None
            fig, ax = plt.subplots(figsize=(6.4, 5))
            lim = np.nanmax(np.abs(np.clip(sa, -10, 10)))
            m = ax.pcolormesh(ux, uy, np.clip(sa, -lim, lim), shading="nearest", cmap="RdBu_r", vmin=-lim, vmax=lim)
            fig.colorbar(m, ax=ax, label="spectral abscissa [1/s]")
            ax.contour(ux, uy, sa, levels=[0], colors="k", linewidths=1.6)
            if "stable" in t:
                _, _, st = grid_image(xs, ys, np.array(t["stable"]))
                undecided = np.isnan(st)
                if undecided.any():  # the certified search could not decide: grey
                    ax.pcolormesh(ux, uy, np.where(undecided, 1.0, np.nan), shading="nearest", cmap="Greys", vmin=0, vmax=2)
                    ax.plot([], [], "s", color="0.5", label="undecided (certificate incomplete)")
            if lk is not None and np.nanmax(lk) > 0 and np.nanmin(lk) < 1:
                ax.contour(ux, uy, lk, levels=[0.5], colors="g", linestyles="--", linewidths=1.4)
            ax.plot([], [], "k-", label="exact boundary")
            if lk is not None:
                ax.plot([], [], "g--", label="LK (26)-(27) boundary at target")
            cg = info["configured_gains"]
            if chart == "gains":
                ax.plot(cg["kp"], cg["kv"], "y*", ms=13, mec="k", label="configured gains")
                title = f"{label}: T = {info['delay']:g} s"
            else:
                ax.plot(info["delay"], cg["kp"], "y*", ms=13, mec="k", label="configured gains")
                title = f"{label}: kv = {info['kv_of_delay_chart']:g} N s/m"
            ax.set_xlabel(xl)
            ax.set_ylabel(yl)
            ax.set_title(title + " (blue: stable, red: unstable)", fontsize=9)
            ax.legend(fontsize=7, loc="upper right")
            save(fig, os.path.join(d, f"chart_{chart}_{kind}.png"))


def potential(d):
    import numpy as np

    t = read_csv(os.path.join(d, "potential_grid.csv"))
    with open(os.path.join(d, "potential.json")) as f:
        s = json.load(f)
    ux, uy, img = grid_image(np.array(t["theta1"]), np.array(t["theta2"]), np.array(t["P"]))
    fig, ax = plt.subplots(figsize=(7, 4.6))
    m = ax.contourf(ux, uy, img, levels=30, cmap="viridis")
    ax.contour(ux, uy, img, levels=30, colors="k", linewidths=0.3)
    fig.colorbar(m, ax=ax, label="P [J]")
    style = {"minimum": ("w*", "minimum"), "saddle": ("rx", "saddle"), "maximum": ("r^", "maximum"), "degenerate": ("m.", "degenerate")}
    seen = set()
    for p in s["stationary_points"]:
        mk, lab = style[p["type"]]
        ax.plot(p["theta"][0], p["theta"][1], mk, ms=12, mec="k", label=None if lab in seen else lab)
        seen.add(lab)
    for p in s["boundary_minima"]:
        ax.plot(p["theta"][0], p["theta"][1], "co", ms=8, mec="k", label=None if "edge" in seen else "minimum on an edge")
        seen.add("edge")
    ax.plot(*s["theta_d"], "ko", mfc="none", ms=16, label="target")
    ax.set_xlabel(r"$\theta_1$ [rad]")
    ax.set_ylabel(r"$\theta_2$ [rad]")
    verdict = "unique minimum at the target" if s["unique_minimum_at_target"] else "NOT a unique minimum at the target"
    ax.set_title(f"Feedforward potential, arrangement '{s['arrangement']}': {verdict}", fontsize=9)
    ax.legend(fontsize=7, loc="lower left")
    save(fig, os.path.join(d, "potential.png"))


def potential_map(d):
    import numpy as np
    from matplotlib.colors import ListedColormap

    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    names = s.get("maps", [n for n in ("default", "paper-printed") if n in s])
    fig, axes = plt.subplots(1, len(names), figsize=(6 * len(names), 5.2))
    cmap = ListedColormap(["#d62728", "#ff9896", "#9edae5", "#2ca02c"])
    for ax, n in zip(np.atleast_1d(axes), names):
        t = read_csv(os.path.join(d, f"potential_map_{n}.csv"))
        code = np.array(t["v_d_positive"]) * (1 + np.array(t["hessian_pd"]) + np.array(t["unique_minimum"]))
        ux, uy, img = grid_image(np.array(t["x"]), np.array(t["y"]), code)
        ax.pcolormesh(ux, uy, img, shading="nearest", cmap=cmap, vmin=-0.5, vmax=3.5)
        mark_ends(ax, s)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        f = s[n]
        ax.set_title(f"'{n}': unique minimum at {100 * f['fraction_v_d_positive_and_unique']:.1f} % of targets", fontsize=9)
    for c, lab in zip(cmap.colors, ["v_d not > 0", "v_d > 0, Hessian not PD", "PD, not unique", "unique minimum"]):
        np.atleast_1d(axes)[-1].plot([], [], "s", color=c, label=lab)
    np.atleast_1d(axes)[-1].legend(fontsize=7, loc="lower left")
    save(fig, os.path.join(d, "potential_map.png"))


def convergence(d):
    t = read_csv(os.path.join(d, "history.csv"))
    with open(os.path.join(d, "best.json")) as f:
        s = json.load(f)
    feas = [v <= 1e-6 for v in t["max_violation"]]
    best, cur = [], float("inf")
    for f_, ok in zip(t["objective"], feas):
        if ok:
            cur = min(cur, f_)
        best.append(cur)
    fig, ax = plt.subplots(figsize=(6.4, 4))
    ax.plot(t["evaluation"], t["objective"], ".", ms=2, color="0.6", label="evaluations")
    ax.plot(t["evaluation"], best, "r-", label="best feasible")
    ax.set_yscale("log")
    ax.set_xlabel("evaluation")
    ax.set_ylabel("objective")
    ax.set_title(f"{s['solver']} ({s['algorithm']}): {s['status'].replace('_', ' ')}, {'converged' if s.get('converged') else 'not converged'}", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, os.path.join(d, "convergence.png"))


def schedule(d):
    """The designed gamma(t), kp(t), kv(t) (knots marked) beside the constant gains they replace, and
    the outcome of each, re-simulated; for the error blend, the gains against the measured error (its
    scale marked)."""
    t = read_csv(os.path.join(d, "schedule.csv"))
    with open(os.path.join(d, "best.json")) as f:
        s = json.load(f)
    by_error = "error" in t
    x = [1e3 * e for e in t["error"]] if by_error else t["t"]
    fig, axes = plt.subplots(3, 1, figsize=(6.4, 6.4), sharex=True, layout="constrained")
    for ax, key, unit in zip(axes, ("gamma", "kp", "kv"), ("N", "N/m", "N s/m")):
        ax.plot(x, t[key], "C0-", lw=1.6, label="error blend" if by_error else "schedule")
        if by_error:
            ax.axvline(1e3 * s["schedule"]["error_scale"], color="0.6", lw=0.8, ls=":")
        else:
            ax.plot(s["schedule"]["knots"], s["schedule"][key], "C0o", ms=4)
        ax.plot(x, t["constant_" + key], "k--", lw=1, label="constant gains")
        ax.set_ylabel(f"{key} [{unit}]")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("measured error |x(t - T) - x_d| [mm] (dotted: error_scale)" if by_error else "t [s]")
    axes[0].legend(fontsize=8, loc="best")
    ts = lambda v: "not settled" if v is None else f"{v:.3f} s"
    peak = lambda v: "-" if v is None else f"{v:.1f} N"
    c = s["constant"]
    axes[0].set_title(f"schedule: t_s(1 mm) {ts(s['settling_time_1mm'])}, peak {peak(s['peak_tension'])};  "
                      f"constant: {ts(c['settling_time_1mm'])}, {peak(c['peak_tension'])}\n"
                      f"({s['solver']}, {s['status'].replace('_', ' ')}; dopri5 1e-10)", fontsize=9)
    save_figure(fig, os.path.join(d, "schedule.png"))


def gradient_check(d):
    """Relative error of the exact gradients against central differences, over the difference step:
    truncation error falls as h^2, rounding rises as 1/h; the exact gradients are right where the V
    bottoms out near the rounding floor."""
    rows = {}
    with open(os.path.join(d, "gradient_check.csv")) as f:
        for r in csv.DictReader(f):
            key = r["objective"]
            h = number(r["relative_step [1]"])
            e = number(r["relative_error [1]"])  # empty (no finite difference: a side diverged) is NaN
            rows.setdefault(key, {}).setdefault(h, float("nan"))
            if e == e:
                rows[key][h] = e if rows[key][h] != rows[key][h] else max(rows[key][h], e)
    fig, ax = plt.subplots(figsize=(6.4, 4.2), layout="constrained")
    for i, (key, per) in enumerate(rows.items()):
        hs = [h for h in sorted(per) if per[h] == per[h]]
        ax.loglog(hs, [max(per[h], 1e-17) for h in hs], "o-", color=f"C{i}", label=key.replace("_", " "))
    ax.set_xlabel("relative step of the central differences")
    ax.set_ylabel("max relative error over the parameters")
    ax.set_title("exact gradients (forward sensitivities) against central differences", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(d, "gradient_check.png"))


def schedule_design(d):
    """The figures of mskstab tune-schedule: convergence, the schedule, and the gradient check (ipopt)."""
    convergence(d)
    schedule(d)
    if os.path.exists(os.path.join(d, "gradient_check.csv")):
        gradient_check(d)


def scheduled_front(d, pareto_dir):
    """The scheduled front beside the constant-gain front (each scheduled point linked to the constant
    point at its bound), and the schedules gamma(t), kp(t), kv(t) at every bound."""
    front = read_csv(os.path.join(d, "front.csv"))
    const = read_csv(os.path.join(pareto_dir, "pareto.csv"))
    ok = [bool(f) and t == t for f, t in zip(const["feasible"], const["settling_time_1mm"])]
    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    cp = [p for p, k in zip(const["peak_tension"], ok) if k]
    ct = [t for t, k in zip(const["settling_time_1mm"], ok) if k]
    order = sorted(range(len(cp)), key=lambda i: cp[i])
    ax.plot([cp[i] for i in order], [ct[i] for i in order], "o-", color="0.45", ms=4, label="constant gains (front)")
    for i, (p0, t0, p1, t1) in enumerate(zip(front["constant_peak_tension"], front["constant_settling_time_1mm"],
                                             front["scheduled_peak_tension"], front["scheduled_settling_time_1mm"])):
        if t1 != t1:
            continue
        ax.annotate("", xy=(p1, t1), xytext=(p0, t0), arrowprops=dict(arrowstyle="->", color="C0", lw=1))
        ax.plot(p1, t1, "D", color="C0", ms=6, label="gain schedule, same bound" if i == 0 else None)
    ax.set_xlabel("peak tension [N]")
    ax.set_ylabel("t_s(1 mm) [s]")
    ax.set_title("settling time against peak tension: constant gains and schedules\n"
                 "(each schedule designed at the bound of the constant point its arrow leaves; dopri5 1e-10)",
                 fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save_figure(fig, os.path.join(d, "scheduled_front.png"))

    fig, axes = plt.subplots(3, 1, figsize=(6.4, 6.8), sharex=True, layout="constrained")
    for i, name in enumerate(front["dir"]):
        name = name if isinstance(name, str) else f"{name:.6g}"  # as the study names it ({:.6g} of P_max)
        sub = os.path.join(d, name)
        t = read_csv(os.path.join(sub, "schedule.csv"))
        with open(os.path.join(sub, "best.json")) as f:
            s = json.load(f)
        by_error = "error" in t
        x = [1e3 * e for e in t["error"]] if by_error else t["t"]
        for ax, key, unit in zip(axes, ("gamma", "kp", "kv"), ("N", "N/m", "N s/m")):
            ax.plot(x, t[key], "-", color=f"C{i}", lw=1.5, label=f"P_max = {front['peak_max'][i]:.0f} N")
            if not by_error:
                ax.plot(s["schedule"]["knots"], s["schedule"][key], "o", color=f"C{i}", ms=3)
            ax.plot(x, t["constant_" + key], ":", color=f"C{i}", lw=1)
            ax.set_ylabel(f"{key} [{unit}]")
            ax.grid(alpha=0.3)
    axes[-1].set_xlabel("measured error |x(t - T) - x_d| [mm]" if by_error else "t [s]")
    axes[0].legend(fontsize=7, ncol=2, loc="best")
    axes[0].set_title("gain schedules at each bound (dotted: the constant front's gains at that bound)", fontsize=9)
    save_figure(fig, os.path.join(d, "schedules.png"))


def pareto(d):
    with open(os.path.join(d, "pareto.json")) as f:
        s = json.load(f)
    fig, ax = plt.subplots(figsize=(6.4, 4.6), layout="constrained")
    style.pareto_front(ax, s["points"], {"paper FB+FF (Table IV)": (s["paper_fbff"]["peak_tension"],
                                                                   s["paper_fbff"]["settling_time_1mm"]),
                                         "paper FF (Table IV)": (s["paper_ff"]["peak_tension"],
                                                                 s["paper_ff"]["settling_time_1mm"])})
    save_figure(fig, os.path.join(d, "pareto.png"))


def roots(d):
    """The certified rightmost characteristic roots in the complex plane, and the roots in the right
    half-plane over the delay (the delay scan's intervals and crossings), with the delay margin."""
    with open(os.path.join(d, "roots.json")) as f:
        s = json.load(f)
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(10.5, 4.2), layout="constrained", width_ratios=(1, 1.25))
    certified = [st == "certified" for st in s["roots_status"]]
    for keep, face, label in ((True, "tab:blue", "certified (every root right of it found)"),
                              (False, "white", "found, not certified complete")):
        z = [r for r, c in zip(s["roots"], certified) if c == keep]
        if z:
            ax.plot([r[0] for r in z], [r[1] for r in z], "o", color="tab:blue", mfc=face, label=label)
    ax.axvline(0, color="k", lw=1.0)
    if s.get("roots_certified_complete_down_to") is not None:
        ax.axvline(s["roots_certified_complete_down_to"], color="0.4", ls="--", lw=0.8,
                   label=f"no other root right of Re s = {s['roots_certified_complete_down_to']:.3g}")
    ax.set_xlabel("Re s [1/s]")
    ax.set_ylabel("Im s [rad/s]")
    ax.set_title(f"{style.controller_name(s['controller'])} at T = {s['delay']:g} s: {s['verdict']}, "
                 f"{s['unstable_count'] if s['unstable_count'] is not None else '?'} root(s) in Re s > 0"
                 + (" (unclamped arm)" if s.get("clamp_active_at_target") else ""), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="best")
    colors = {"stable": "#a1d99b", "unstable": "#fc9272"}
    for iv in s["delay_intervals"]:
        # the verdict as a band below the axis, the count of unstable roots as the step above it (none
        # where the count is not known)
        bx.fill_between([iv["from"], iv["to"]], -0.5, -0.1, color=colors.get(iv["verdict"], "0.8"), lw=0)
        if iv["unstable_count"] is not None:
            bx.plot([iv["from"], iv["to"]], [iv["unstable_count"]] * 2, color="k", lw=1.2)
    for c in s["crossings"]:
        bx.axvline(c["delay"], color="0.5", lw=0.6, ls=":")
    if s["delay_margin"] is not None:
        bx.axvline(s["delay_margin"], color="k", ls="--", label=f"delay margin {s['delay_margin']:.4g} s")
    bx.axvline(s["delay"], color="tab:blue", lw=1.0, label=f"T = {s['delay']:g} s")
    top = max([iv["unstable_count"] or 0 for iv in s["delay_intervals"]] + [1])
    bx.set_ylim(-0.5, top + 0.5)
    bx.set_xlim(0, max(s["delay_scan_max"], 1.05 * s["delay"]))
    bx.yaxis.set_major_locator(matplotlib.ticker.MaxNLocator(integer=True))
    bx.set_xlabel("delay T [s]")
    bx.set_ylabel("roots in Re s > 0")
    bx.plot([], [], "s", color=colors["stable"], label="stable (band)")
    bx.plot([], [], "s", color=colors["unstable"], label="unstable (band)")
    if any(iv["verdict"] not in colors for iv in s["delay_intervals"]):
        bx.plot([], [], "s", color="0.8", label="undecided (band; no count)")
    if s["crossings"]:
        bx.plot([], [], color="0.5", lw=0.6, ls=":", label="a root pair crosses the axis")
    bx.set_title("Roots in the right half-plane over the delay"
                 + ("" if s.get("delay_margin_certified", True) else " (not certified)"), fontsize=9)
    bx.legend(fontsize=7, loc="best")
    save_figure(fig, os.path.join(d, "roots.png"))


def design_force(d):
    """The designed internal force k_e per muscle beside the uniform design, and v_d at each target."""
    import numpy as np

    with open(os.path.join(d, "design_force.json")) as f:
        s = json.load(f)
    k = np.array([np.nan if v is None else v for v in s["k_e"]], dtype=float)
    names = s.get("muscles", [f"{i + 1}" for i in range(len(k))])
    targets = [t for t in s["targets"] if t.get("v_d") is not None]
    width = 0.8 / (1 + len(targets))
    fig, ax = plt.subplots(figsize=(max(6.0, 0.9 * len(k) + 2), 4.2), layout="constrained")
    pos = np.arange(len(k))
    ax.bar(pos, k, width, color="tab:purple", label="k_e (designed)")
    for j, t in enumerate(targets):
        ax.bar(pos + (j + 1) * width, [np.nan if v is None else v for v in t["v_d"]], width, color=matplotlib.cm.Greys(0.35 + 0.5 * j / max(1, len(targets))),
               label=f"v_d at x_d = ({t['x_d'][0]:g}, {t['x_d'][1]:g}) m")
    ax.axhline(s["v_min"], color="k", ls="--", lw=0.8, label=f"v_min = {s['v_min']:g} N")
    ax.set_xticks(pos + 0.4 - width / 2, names, rotation=30 if len(k) > 6 else 0, ha="right" if len(k) > 6 else "center",
                  fontsize=8 if len(k) > 6 else None)
    ax.set_xlabel("muscle")
    ax.set_ylabel("force [N]")
    u = s.get("uniform", {})
    # The comparison with the uniform design only for a design that converged (an infeasible one's
    # total is no design's).
    extra = (f" against {u['total_force']:.4g} N uniform ({-100 * s['reduction']:+.0f} %)"
             if s.get("converged") and u.get("total_force") is not None and s.get("reduction") is not None else "")
    total = f"total {s['total_force']:.4g} N" if s.get("total_force") is not None else "no total"
    ax.set_title(f"Internal-force design ({s['solver']}, {s['status'].replace('_', ' ')}): {total}{extra}", fontsize=9)
    ax.grid(alpha=0.3, axis="y")
    ax.legend(fontsize=7)
    save_figure(fig, os.path.join(d, "design_force.png"))


def basin_panels(s, maps):
    """The maps worth a panel: the configured delay, the regional margin's delay (the largest map at
    which every start converges) and the first delay above it at which some start does not."""
    by_delay = {m["delay"]: m for m in maps}
    picks = []
    def add(T, why):
        if T is not None and T in by_delay and all(T != p[0] for p in picks):
            picks.append((T, why))
    add(s.get("delay"), "configured delay")
    rm = s["regional_delay_margin"]
    if rm["value"] is not None:
        add(rm["value"], "regional delay margin" + (", a lower bound" if rm["lower_bound_only"] else ""))
        above = [m["delay"] for m in maps if m["delay"] > rm["value"] and not m["all_converge"]]
        add(min(above) if above else None, "first delay above it")
    for m in s["maps"]:  # fill up to four with the sweep's delays
        if len(picks) >= 4:
            break
        add(m["delay"], "swept delay")
    return sorted(picks)[:4]


def basin(d):
    """Convergence maps: each start's verdict as colour, t_s as contours, the settled-by-t_f boundary,
    the LK region and the fixed end; over a delay sweep, the converging share and the number of starts
    that do not converge against T, with the regional delay margin and its flags."""
    import numpy as np
    from matplotlib.colors import ListedColormap
    import matplotlib.tri as mtri

    t = read_csv(os.path.join(d, "basin.csv"))
    with open(os.path.join(d, "summary.json")) as f:
        s = json.load(f)
    delay = np.array(t["delay"])
    verdict = np.array([VERDICTS.index(v) for v in t["convergence"]], dtype=float)
    settled = np.array([v == "settled" for v in t["status_at_t_final"]], dtype=float)
    simulated = np.array(t["simulated"]) > 0
    maps = s["maps"] + s.get("bisection_maps", [])
    role_of_row = np.array(t["map"])

    def rows_of(T):
        """The map a panel's delay T belongs to, and its rows of basin.csv (which rounds to 12 digits)."""
        role = "sweep" if any(m["delay"] == T for m in s["maps"]) else "bisection"
        return role, np.isclose(delay, T, rtol=0, atol=1e-9) & (role_of_row == role)

    panels = basin_panels(s, maps)
    n = len(panels)
    cols = 1 if n == 1 else 2
    rows = (n + cols - 1) // cols
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols + 1.6, 4.2 * rows), squeeze=False,
                             sharex=True, sharey=True, constrained_layout=True)
    over = s["over"]
    fixed = s["x_d"] if over == "starts" else s["x0"]
    contours = None
    # One set of settling-time levels and one colour scale for every panel (log-spaced: t_s spans 0.5 to 40 s).
    from matplotlib.colors import LogNorm
    ts_all = np.array(t["t_s"])[simulated & (verdict <= 1) & (np.nan_to_num(np.array(t["t_s"])) > 0)]
    ts_max = np.nanmax(ts_all) if np.isfinite(ts_all).any() else 1.0
    levels = [v for v in (0.5, 1, 1.5, 2, 3, 4, 5, 7.5, 10, 15, 20, 30, 40) if v <= ts_max]
    norm = LogNorm(vmin=0.5, vmax=max(ts_max, 1.0))
    for k, (T, why) in enumerate(panels):
        ax = axes[k // cols][k % cols]
        role, sel = rows_of(T)
        x, y = np.array(t["x"])[sel], np.array(t["y"])[sel]
        ux, uy, img = grid_image(x, y, verdict[sel])
        ax.pcolormesh(ux, uy, img, shading="nearest", cmap=ListedColormap(VERDICT_COLORS), vmin=-0.5,
                      vmax=len(VERDICTS) - 0.5, rasterized=True)
        # t_s of the simulated starts that converge, as contours inside the converging region.
        ok = sel & simulated & (verdict <= 1) & (np.nan_to_num(np.array(t["t_s"])) > 0)
        px, py, pt = np.array(t["x"])[ok], np.array(t["y"])[ok], np.array(t["t_s"])[ok]
        if len(px) >= 3:
            tri = mtri.Triangulation(px, py)
            edge = 1.5 * np.sqrt(2) * s["grid_spacing"]
            xt, yt = px[tri.triangles], py[tri.triangles]
            longest = np.max(np.hypot(xt - np.roll(xt, 1, axis=1), yt - np.roll(yt, 1, axis=1)), axis=1)
            tri.set_mask(longest > edge)
            if len(levels) >= 2:
                contours = ax.tricontour(tri, pt, levels=levels, cmap="viridis", norm=norm, linewidths=0.7)
        _, _, st = grid_image(x, y, settled[sel])
        if np.nanmin(st) < 0.5 < np.nanmax(st):
            ax.contour(ux, uy, np.nan_to_num(st, nan=1.0), levels=[0.5], colors="k", linewidths=0.8, linestyles=":")
        lk = np.array(t["lk"])[sel]
        if np.isfinite(lk).any() and lk[np.isfinite(lk)].max() > 0:
            _, _, lki = grid_image(x, y, lk)
            ax.contour(ux, uy, np.nan_to_num(lki), levels=[0.5], colors="k", linewidths=1.0, linestyles="--")
        ax.plot(*fixed, "w*", ms=13, mec="k")
        mp = next(m for m in maps if m["delay"] == T and m["map"] == role)
        radius = mp["all_converge_radius"]
        if radius is not None:
            ax.add_patch(plt.Circle(fixed, radius, fill=False, color="k", lw=1.0))
        r = 1.02 * max(np.abs(x).max(), np.abs(y).max())
        ax.set_xlim(-r, r)
        ax.set_ylim(-r, r)
        ax.set_aspect("equal")
        bad = mp["points"] - round(mp["converging_share"] * mp["points"])
        share = "every start converges" if bad == 0 else f"{bad} of {mp['points']} starts do not converge"
        ax.set_title(f"T = {T:g} s ({why})\n{share}" + (f"; all within {1000 * radius:.0f} mm" if radius else ""),
                     fontsize=9)
        if k % cols == 0:
            ax.set_ylabel("y [m]")
        if k // cols == rows - 1:
            ax.set_xlabel("x [m]")
    for k in range(n, rows * cols):
        axes[k // cols][k % cols].set_visible(False)
    handles = [plt.Rectangle((0, 0), 1, 1, fc=c, ec="0.5") for c in VERDICT_COLORS]
    handles += [plt.Line2D([], [], color="k", ls=":", lw=0.8), plt.Line2D([], [], color="k", ls="--"),
                plt.Line2D([], [], color="k", lw=1.0)]
    labels = ["converged", f"slow (in the band only after t_f = {s['t_final']:g} s)",
              f"not converged by {s['max_horizon']:g} s", f"edge of 'settled by t_f = {s['t_final']:g} s'",
              "LK (26)-(27) hold inside", "every start converges inside"]
    if not s.get("lk_derived", True):  # n joints: (26)-(27) are derived with J invertible only
        del handles[len(VERDICT_COLORS) + 1], labels[len(VERDICT_COLORS) + 1]
    # Simulated starts that diverged, marked: why a start does not converge is known where it was run.
    div = np.array([w == "diverged" for w in t["why_not_converged"]])
    for k, (T, why) in enumerate(panels):
        sel = rows_of(T)[1] & div
        if sel.any():
            axes[k // cols][k % cols].plot(np.array(t["x"])[sel], np.array(t["y"])[sel], "r.", ms=2)
    handles.append(plt.Line2D([], [], color="r", marker=".", ls="", ms=4))
    labels.append("diverged (simulated)")
    # The key below the panels, the colour bar beside them: nothing sits far from what it explains.
    fig.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, 0.0), ncol=3 if cols > 1 else 2,
               fontsize=8, frameon=False)
    if contours is not None:
        bar = fig.colorbar(contours, ax=axes.ravel().tolist(), location="right", shrink=0.6, pad=0.02, aspect=30,
                           label="settling time t_s [s] (contours)")
        bar.set_ticks(levels)
        bar.set_ticklabels([f"{v:g}" for v in levels])
        bar.minorticks_off()
    what = "start points to the target" if over == "starts" else "targets from the start"
    g = s["gains"]
    name = style.controller_name(s["controller"])
    arm = f"arm '{s['arm']}'{' (chain)' if s['arm'] == 'paper' else ''}, " if s.get("arm_model") == "chain" else ""
    fig.suptitle(f"{arm}{name}: {what} (Kp = {g['Kp'][0]:g} I, Kv = {g['Kv'][0]:g} I"
                 + (f", gamma = {g['gamma']:g} N" if s["controller"] != "fb" else "") + ")", fontsize=10)
    save_figure(fig, os.path.join(d, "basin.png"))
    sweep_maps = s["maps"]
    if len(sweep_maps) > 1:
        fig, (ax, axn) = plt.subplots(2, 1, figsize=(6.4, 5.6), sharex=True, constrained_layout=True)
        T = [m["delay"] for m in sweep_maps]
        bis = s.get("bisection_maps", [])
        ax.plot(T, [100 * m["converging_share"] for m in sweep_maps], "o-", label="converge (verdict)")
        ax.plot(T, [100 * m["settled_share"] for m in sweep_maps], "s--", ms=4, color="0.5",
                label=f"settled by t_f = {s['t_final']:g} s")
        if bis:
            ax.plot([m["delay"] for m in bis], [100 * m["converging_share"] for m in bis], "x", color="k",
                    label="bisection maps")
        ax.set_ylabel("starts [%]")
        ax.set_ylim(-3, 103)
        notconv = lambda m: m["points"] - round(m["converging_share"] * m["points"])
        axn.plot(T, [notconv(m) for m in sweep_maps], "o-")
        if bis:
            axn.plot([m["delay"] for m in bis], [notconv(m) for m in bis], "x", color="k")
        axn.set_yscale("symlog", linthresh=1)
        worst = max(notconv(m) for m in sweep_maps + bis)
        axn.set_ylim(0, max(10, 2 * worst))  # 0, 1, 10, ...: a sweep where all converge shows a flat 0
        axn.yaxis.set_major_formatter(matplotlib.ticker.FuncFormatter(lambda v, _: f"{v:g}"))
        axn.set_ylabel("starts that do not converge")
        axn.set_xlabel("delay T [s]")
        axn.set_xticks(T)
        axn.set_xticklabels([f"{v:g}" for v in T], rotation=45 if len(T) > 8 else 0, fontsize=8)
        rm = s["regional_delay_margin"]
        if rm["value"] is not None:
            flags = [f for f, on in (("a lower bound only", rm["lower_bound_only"]),
                                     ("non-monotone: fails at a smaller delay too", rm["non_monotone"])) if on]
            label = f"regional delay margin {rm['value']:g} s" + (f" ({'; '.join(flags)})" if flags else "")
            for a in (ax, axn):
                a.axvline(rm["value"], color="k", lw=1, ls=":", label=label if a is ax else None)
        else:
            ax.set_title("no delay of the sweep has every start converge", fontsize=9)
        for a in (ax, axn):
            a.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
        save_figure(fig, os.path.join(d, "delays.png"))
    if os.path.exists(os.path.join(d, "gains.csv")):
        g = read_csv(os.path.join(d, "gains.csv"))
        second = "kv" if "kv" in g else "gamma"
        ux, uy, frac = grid_image(np.array(g["kp"]), np.array(g[second]), np.array(g["converging_share"]) * 100)
        _, _, lin = grid_image(np.array(g["kp"]), np.array(g[second]), np.array(g["linear_stable"]))
        _, _, lk = grid_image(np.array(g["kp"]), np.array(g[second]), np.array(g["lk_target"]))
        fig, ax = plt.subplots(figsize=(6.4, 5), constrained_layout=True)
        m = ax.pcolormesh(ux, uy, frac, shading="nearest", cmap="magma", vmin=0, vmax=100)
        fig.colorbar(m, ax=ax, label="starts that converge [%]")
        if np.nanmax(lin) > 0 and np.nanmin(lin) < 1:
            ax.contour(ux, uy, np.nan_to_num(lin), levels=[0.5], colors="c", linewidths=1.5)
        if np.nanmax(lk) > 0 and np.nanmin(lk) < 1:
            ax.contour(ux, uy, np.nan_to_num(lk), levels=[0.5], colors="w", linewidths=1.2, linestyles="--")
        gs = s["gains"]
        ax.plot(gs["Kp"][0], gs["Kv"][0] if second == "kv" else gs["gamma"], "c*", ms=13, mec="k", label="configured")
        ax.plot([], [], "c-", label="linearisation stable (certified) inside")
        ax.plot([], [], "w--", label="LK (26)-(27) at the target inside")
        ax.set_xlabel("kp [N/m]  (Kp = kp I)")
        ax.set_ylabel("kv [N s/m]  (Kv = kv I)" if second == "kv" else "gamma [N]")
        ax.set_title(f"{style.controller_name(s['controller'])}, T = {s['gain_map']['delay']:g} s: share of starts that converge\n"
                     f"({s['gain_map']['grid_spacing'] * 1000:g} mm start grid)", fontsize=9)
        ax.legend(fontsize=7, loc="upper right", facecolor="0.8")
        save_figure(fig, os.path.join(d, "gains.png"))


def main(argv):
    argv = list(argv)
    while len(argv) > 2 and argv[1] in ("--formats", "--dpi"):
        if argv[1] == "--formats":
            formats = [f for f in argv[2].split(",") if f]
            bad = [f for f in formats if f not in FORMATS]
            if bad or not formats:
                print(f"plots.py: --formats {argv[2]}: each must be one of {', '.join(FORMATS)}", file=sys.stderr)
                return 2
            OUTPUT["formats"] = formats
        else:
            OUTPUT["dpi"] = int(argv[2])
        del argv[1:3]
    if len(argv) < 2:
        print(__doc__)
        return 2
    cmd, args = argv[1], argv[2:]
    if cmd == "simulation":
        simulation(args[0])
    elif cmd == "study":
        study(args[0], args[1:])
    elif cmd == "scheduled_front":
        scheduled_front(args[0], args[1])
    elif cmd in ("lk_map", "charts", "potential", "potential_map", "convergence", "pareto", "basin", "roots",
                 "design_force", "schedule", "gradient_check", "schedule_design"):
        globals()[cmd](args[0])
    else:
        print(f"unknown figure command {cmd}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
