"""Figures of results, for notebooks and papers: each function draws one result on a matplotlib
axes (``ax=``, a new figure when None) and returns the axes, so that panels compose and a caller
restyles them. Units in the labels; plain-language titles. The command line's own figures are
drawn from its files by ``plots.py``; these draw from the objects in memory.

    fig, ax = plt.subplots(1, 2, layout="constrained")
    mskstab.plotting.path(run, ax=ax[0]); mskstab.plotting.lk_map(lk, "delta", ax=ax[1])
    fig.savefig("figure.pdf")
"""
from __future__ import annotations

from typing import Any, Optional

import numpy as np

from . import figure_style as _style  # shared with plots.py, the command line's figures
from .figure_style import COLORS, CONTROLLERS, VERDICT_COLORS, VERDICT_LABELS  # noqa: F401


def _axes(ax: Any = None, **subplots: Any):
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt
    return plt.subplots(layout="constrained", **subplots)[1]


def outcome_text(outcome: Any) -> str:
    """A run's status in words: 'settled to 1 mm in 1.94 s', 'not settled by t = 2.5 s', 'diverged at t = 0.80 s'."""
    return _style.outcome_text(outcome.status, outcome.settling_time_1mm, outcome.t_end)


def path(run: Any, ax: Any = None, label: Optional[str] = None, **style: Any):
    """The end-point path of a Simulation in the plane (like the paper's Fig. 4), with start and target."""
    ax = _axes(ax)
    ax.plot(run.x[:, 0], run.x[:, 1], label=label or _style.controller_name(run.controller), **style)
    ax.plot(*run.x[0], "ko", ms=5)
    ax.plot(*run.x_d, "k*", ms=11)
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    return ax


def position(run: Any, axes: Any = None, label: Optional[str] = None, **style: Any):
    """x(t) and y(t) of a Simulation on two axes (like the paper's Fig. 3), with the target dashed."""
    if axes is None:
        import matplotlib.pyplot as plt
        axes = plt.subplots(1, 2, figsize=(9, 3.4), layout="constrained")[1]
    for k, (a, name) in enumerate(zip(axes, ("x", "y"))):
        a.plot(run.t, run.x[:, k], label=label or _style.controller_name(run.controller), **style)
        a.axhline(run.x_d[k], color="k", ls="--", lw=0.8)
        a.set(xlabel="time [s]", ylabel=f"{name} [m]")
    return axes


def tensions(run: Any, ax: Any = None):
    """The applied muscle tensions of a Simulation over time (like the paper's Fig. 5)."""
    ax = _axes(ax)
    for i in range(run.alpha.shape[1]):
        ax.plot(run.t, run.alpha[:, i], label=fr"$\alpha_{{{i + 1}}}$")
    ax.set(xlabel="time [s]", ylabel="muscle tension [N]",
           title=f"{_style.controller_name(run.controller)}: {outcome_text(run.outcome)}")
    ax.legend(ncol=3, fontsize=8)
    return ax


def chart(charts: Any, controller: str = "fbff", which: str = "gains", ax: Any = None, limit: float = 6.0):
    """A stability chart of a ChartAnalysis: the certified spectral abscissa [1/s] over (kp, kv)
    (which='gains') or (T, kp) (which='delays'), coloured symmetrically on [-limit, limit] with the
    exact boundary (abscissa 0, black) and where (26)-(27) hold at the target (green, dashed)."""
    ax = _axes(ax)
    c = getattr(charts, controller)[which]
    xs, ys = (c["kp"], c["kv"]) if which == "gains" else (c["T"], c["kp"])
    a = np.clip(c["spectral_abscissa"], -limit, limit)
    mesh = ax.pcolormesh(xs, ys, a, cmap="RdBu_r", vmin=-limit, vmax=limit, shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label=f"spectral abscissa [1/s] (clipped to ±{limit:g})")
    ax.contour(xs, ys, c["spectral_abscissa"], levels=[0], colors="k", linewidths=1.2)
    ax.plot([], [], "k-", label="exact stability boundary")
    if "lk_target" in c and c["lk_target"].any():
        ax.contour(xs, ys, c["lk_target"].astype(float), levels=[0.5], colors="g", linestyles="--")
        ax.plot([], [], "g--", label="edge of where (26)-(27) hold at the target")
    ax.legend(fontsize=8, loc="upper right")
    info = charts.summary[controller]
    name = _style.controller_name(controller)
    if which == "gains":
        ax.set(xlabel="kp [N/m]", ylabel="kv [N s/m]", title=f"{name} at T = {info['delay']:g} s")
    else:
        ax.set(xlabel="delay T [s]", ylabel="kp [N/m]", title=f"{name} at kv = {info['kv_of_delay_chart']:g} N s/m")
    return ax


def lk_map(lk: Any, name: str = "delta", ax: Any = None):
    """One array of an LkMapAnalysis over the workspace (c26, c27, delta, eta [N/m], eta_over_delta,
    max_delay [s]) on its grid, with the zero contour of c26, c27 and delta (where the condition
    starts to hold)."""
    ax = _axes(ax)
    g = lk.grid(name)
    units = {"c26": "[N/m]", "c27": "[N/m]", "delta": "[N/m]", "eta": "[N/m]", "eta_over_delta": "[1]",
             "max_delay": "[s]"}
    values = np.where(np.isfinite(g.values), g.values, np.nan)
    if name in ("c26", "c27", "delta"):
        lim = np.nanmax(np.abs(values))
        mesh = ax.pcolormesh(g.x, g.y, values, cmap="RdBu", vmin=-lim, vmax=lim, shading="nearest")
        if np.nanmin(values) < 0 < np.nanmax(values):  # the condition's boundary, where it has one
            ax.contour(g.x, g.y, values, levels=[0], colors="k", linewidths=1.0)
            ax.plot([], [], "k-", lw=1.0, label=f"{name} = 0 (the condition holds on the blue side)")
            ax.legend(fontsize=8, loc="lower left")
    else:
        mesh = ax.pcolormesh(g.x, g.y, values, cmap="viridis", shading="nearest")
    ax.figure.colorbar(mesh, ax=ax, label=f"{name} {units.get(name, '')}")
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal")
    return ax


def basin_map(basin: Any, map: int = 0, ax: Any = None):
    """One convergence map of a BasinAnalysis (by increasing delay): each start's verdict as colour
    (converged, slow, not converged) and the fixed end (the target) as a star."""
    from matplotlib.colors import ListedColormap
    from matplotlib.patches import Patch
    ax = _axes(ax)
    m = basin.maps[map]
    g = basin.grid("convergence_code", map)
    ax.pcolormesh(g.x, g.y, g.values, cmap=ListedColormap(VERDICT_COLORS), vmin=-0.5, vmax=2.5, shading="nearest")
    ax.plot(*m["fixed_end"], "w*", ms=13, mec="k")
    if m["all_converge_radius"] is not None:
        import matplotlib.pyplot as plt
        ax.add_patch(plt.Circle(m["fixed_end"], m["all_converge_radius"], fill=False, color="k"))
    bad = int(np.sum(m["convergence_code"] == 2))
    ax.set(xlabel="x [m]", ylabel="y [m]", aspect="equal",
           title=f"T = {m['delay']:g} s: " + ("every start converges" if bad == 0 else
                                            f"{bad} of {len(m['convergence'])} starts do not converge"))
    ax.legend([Patch(fc=c, ec="0.5") for c in VERDICT_COLORS], VERDICT_LABELS,
              fontsize=8, loc="lower left")
    return ax


def delay_sweep(basin: Any, ax: Any = None):
    """The share of starts that converge against the delay over a BasinAnalysis's sweep, with the
    regional delay margin (dotted) and whether it is only a lower bound."""
    ax = _axes(ax)
    T = [m["delay"] for m in basin.maps]
    ax.plot(T, [100 * float(np.mean(m["convergence_code"] <= 1)) for m in basin.maps], "o-",
            label="converge (converged or slow)")
    ax.plot(T, [100 * float(np.mean(m["convergence_code"] == 0)) for m in basin.maps], "s--", ms=4, color="0.4",
            label="converged within t_f")
    rm = basin.summary["regional_delay_margin"]
    if rm["value"] is not None:
        ax.axvline(rm["value"], color="k", ls=":",
                   label=f"regional delay margin {rm['value']:.3f} s" + (" (a lower bound)" if rm["lower_bound_only"] else ""))
    ax.set(xlabel="delay T [s]", ylabel="starts [%]", ylim=(-3, 103))
    ax.legend(fontsize=8)
    return ax


def pareto(front: Any, ax: Any = None):
    """A ParetoFront: least settling time against peak tension; filled points converged locally,
    hollow ones stopped short of convergence (budget, round-off), crossed ones stay far below their
    bound; with the paper's FB+FF and FF gains. The same figure as `mskstab pareto` draws."""
    ax = _axes(ax)
    keys = ("peak_tension", "settling_time_1mm", "feasible", "converged", "bound_active")
    points = [{k: v for k, v in zip(keys, row)} for row in zip(*(getattr(front, k) for k in keys))]
    for p in points:
        p["settling_time_1mm"] = None if not np.isfinite(p["settling_time_1mm"]) else float(p["settling_time_1mm"])
    _style.pareto_front(ax, points, {name: (o.peak_tension, o.settling_time_1mm) for name, o in
                                     (("paper FB+FF (Table IV)", front.paper_fbff), ("paper FF (Table IV)", front.paper_ff))})
    return ax
