"""What every mskstab figure shares, whoever draws it: the controllers' names and colours, the basin
verdicts' colours and words, a run's outcome in words, and the Pareto front's markers. plots.py
(the command line's figures, from its files) and mskstab.plotting (figures of results in memory)
both import it, so the two cannot drift apart. It needs nothing but matplotlib's axes it is given:
plots.py runs without the mskstab package, with this file beside it.
"""
import math

CONTROLLERS = {"fbff": "FB+FF", "ff": "FF", "fb": "FB"}  # controller.kind -> the paper's name
COLORS = {"FB+FF": "tab:red", "FF": "tab:blue", "FB": "tab:green"}  # by the paper's name

# A basin map's verdicts (convergence_code 0, 1, 2), their colours and their words.
VERDICTS = ["converged", "slow", "not_converged"]
VERDICT_COLORS = ["#e5f5e0", "#fee391", "#9e9e9e"]
VERDICT_LABELS = ["converged", "slow", "not converged"]


def controller_name(kind):
    """'fbff' -> 'FB+FF'; another name unchanged."""
    return CONTROLLERS.get(kind, kind)


def outcome_text(status, settling_time_1mm=None, t_end=None, t_final=None):
    """A run's status in words: 'settled to 1 mm in 1.94 s', 'not settled by t = 2.5 s',
    'diverged at t = 0.80 s'."""
    if status == "diverged":
        return f"diverged at t = {t_end if t_end is not None else math.nan:.2f} s"
    if status == "settled" and settling_time_1mm is not None:
        return f"settled to 1 mm in {settling_time_1mm:.2f} s"
    t_f = t_final if t_final is not None else t_end
    return "not settled" + (f" by t = {t_f:g} s" if t_f is not None else "")


def pareto_front(ax, points, paper, what="tuned front (kp, kv, gamma)", color="tab:purple"):
    """Draws a Pareto front of settling time against peak tension on `ax`.

    points: dicts with peak_tension [N], settling_time_1mm [s] (None: not settled), feasible,
        converged, bound_active (pareto.json's points, or a ParetoFront's arrays row by row).
    paper: {label: (peak_tension [N], settling_time_1mm [s] or None)} of the paper's gains.
    Filled points converged locally and their bound binds; hollow ones stopped short of convergence
    (budget, round-off); a cross marks a point whose peak stays far below its bound."""
    pts = [p for p in points if p["feasible"] and p["settling_time_1mm"] is not None]
    ax.plot([p["peak_tension"] for p in pts], [p["settling_time_1mm"] for p in pts], "-", color=color, lw=1)
    for label, converged, face in (("converged locally", True, color),
                                   ("stopped short of convergence (budget, round-off)", False, "white")):
        g = [p for p in pts if bool(p.get("converged", True)) == converged]
        if g:
            ax.plot([p["peak_tension"] for p in g], [p["settling_time_1mm"] for p in g], "o", color=color,
                    mec=color, mfc=face, label=f"{what}: {label}")
    below = [p for p in pts if not p.get("bound_active", True)]
    if below:
        ax.plot([p["peak_tension"] for p in below], [p["settling_time_1mm"] for p in below], "x", color="k", ms=9,
                label="peak tension far below its bound")
    for (label, (peak, ts)), mk in zip(paper.items(), ("r*", "bs", "g^")):
        if ts is not None:
            ax.plot(peak, ts, mk, ms=12, mec="k", label=label)
    ax.set_xlabel("peak tension [N]")
    ax.set_ylabel("settling time to 1 mm [s]")
    ax.set_title("Least settling time at each bound on the peak tension", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
