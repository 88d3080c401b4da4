"""mskstab: stability analysis and gain design of planar musculoskeletal arms under delayed visual
feedback (Matsutani et al.'s two-link, six-muscle arm, and any planar arm), from Python.

Every analysis takes a configuration (None: the paper's; a mskstab.Config; a dict; or a TOML file's
path), "key=value" overrides (as --set) and keyword shortcuts (``delay=0.5, kp=20``), validates them
as the command line does (bad input raises mskstab.InputError, a ValueError, with the command
line's message), runs one library analysis with the GIL released (Ctrl-C raises KeyboardInterrupt)
and returns a typed result: numpy arrays with documented shapes and units, grid-shaped maps
(``.grid(name)``), a ``summary`` dict (the JSON the command line writes) and ``save(out)``, which
writes the command line's files. SI units throughout: m, rad, s, N, kg.

    import mskstab
    run = mskstab.simulate(delay=0.2)
    run.outcome.status, run.outcome.settling_time_1mm   # ('settled', 1.937...)
    run.t, run.x                                        # [s] (n,), [m] (n, 2)

``python3 -m mskstab`` runs the command line. The documentation is in the repository's docs/.
"""
from . import _core
from ._calls import ANALYSES, SHORTCUTS, with_shortcuts
from ._core import (  # noqa: F401  (the bound types, re-exported)
    BasinAnalysis, ChartAnalysis, Config, ForceDesignResult, InputError, LkMapAnalysis, Outcome, ParetoFront,
    PlanarArm, PotentialAnalysis, PotentialMapAnalysis, RootsAnalysis, ScheduleTuneResult, Simulation, TuneResult,
    __version__, paper_config)
from ._core import Basin, Charts, ForceDesign, LkMap, Pareto, Potential, PotentialMap, Roots, Tuning  # noqa: F401
from . import plotting  # noqa: F401  (figures of results: mskstab.plotting.path(run, ax=...))
from ._results import Detached, Grid, install as _install, to_grid

_install()

planar_arm = _core.planar_arm  # the arm alone: no scenario, so no shortcuts
inspect = with_shortcuts(_core.inspect)
simulate = with_shortcuts(_core.simulate)
roots = with_shortcuts(_core.roots)
lk_map = with_shortcuts(_core.lk_map)
chart = with_shortcuts(_core.chart)
potential = with_shortcuts(_core.potential)
potential_map = with_shortcuts(_core.potential_map)
basin = with_shortcuts(_core.basin)
tune = with_shortcuts(_core.tune)
tune_schedule = with_shortcuts(_core.tune_schedule)
pareto = with_shortcuts(_core.pareto)
design_force = with_shortcuts(_core.design_force)

# The bound types print and pickle as mskstab.<name>.
for _name in ("BasinAnalysis", "ChartAnalysis", "Config", "ForceDesignResult", "InputError", "LkMapAnalysis",
              "Outcome", "ParetoFront", "PlanarArm", "PotentialAnalysis", "PotentialMapAnalysis", "RootsAnalysis",
              "ScheduleTuneResult", "Simulation", "TuneResult"):
    getattr(_core, _name).__module__ = "mskstab"
del _name

__all__ = ["Config", "InputError", "Detached", "Grid", "to_grid", "plotting", "SHORTCUTS", "paper_config", "__version__",
           "PlanarArm", "planar_arm", "Outcome", "Simulation", "RootsAnalysis", "LkMapAnalysis", "ChartAnalysis", "PotentialAnalysis",
           "PotentialMapAnalysis", "BasinAnalysis", "TuneResult", "ScheduleTuneResult", "ParetoFront", "ForceDesignResult",
           *ANALYSES]
