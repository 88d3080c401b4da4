"""What the package adds to the bound result types: readable reprs, grid-shaped maps for
``pcolormesh`` and ``contour``, integer status codes, and ``to_dataframe()`` where pandas is
installed. The arrays themselves come from the library through ``mskstab._core``."""
from __future__ import annotations

import copy
import os
import tempfile
import types
from typing import Any, Dict, List, NamedTuple, Optional, Sequence

import numpy as np

from . import _core


class Grid(NamedTuple):
    """A workspace map on its grid: ``values[j, i]`` is at ``(x[i], y[j])``; NaN where the map has
    no point (outside the workspace, in the singular band). Ready for
    ``ax.pcolormesh(g.x, g.y, g.values)`` and ``ax.contour(g.x, g.y, g.values)``."""
    x: np.ndarray       # (nx,) [m]
    y: np.ndarray       # (ny,) [m]
    values: np.ndarray  # (ny, nx)
    name: str = ""


def to_grid(points: np.ndarray, values: np.ndarray, name: str = "", spacing: Optional[float] = None) -> Grid:
    """The values at `points` (n, 2) [m] of a regular grid, as a (ny, nx) array with NaN elsewhere.
    The spacing is the grid's finest (found from the points unless given); bool values become 0/1."""
    p = np.asarray(points, dtype=float).reshape(-1, 2)
    v = np.asarray(values)
    if v.shape[0] != p.shape[0]:
        raise ValueError(f"{name or 'values'} has {v.shape[0]} entries for {p.shape[0]} points")
    if v.dtype.kind not in "biuf":
        raise TypeError(f"{name or 'values'} is not numeric (dtype {v.dtype}); give a numeric array (a basin map's "
                        "verdicts are numeric as convergence_code)")
    if p.shape[0] == 0:
        return Grid(np.empty(0), np.empty(0), np.empty((0, 0)), name)
    if spacing is None:
        steps = [np.diff(np.unique(np.round(p[:, k], 12))) for k in (0, 1)]
        steps = np.concatenate([s[s > 1e-12] for s in steps])
        spacing = float(steps.min()) if steps.size else 1.0
    lo = p.min(axis=0)
    idx = np.rint((p - lo) / spacing).astype(int)
    nx, ny = idx[:, 0].max() + 1, idx[:, 1].max() + 1
    out = np.full((ny, nx), np.nan)
    out[idx[:, 1], idx[:, 0]] = v.astype(float)
    return Grid(lo[0] + spacing * np.arange(nx), lo[1] + spacing * np.arange(ny), out, name)


def _map_grid(m: Dict[str, Any], name: str) -> Grid:
    return to_grid(m["x"], m[name], name)


def _number(v: Any, unit: str = "", digits: int = 4) -> str:
    if v is None or (isinstance(v, float) and np.isnan(v)):
        return "None"
    return f"{v:.{digits}g}{' ' + unit if unit else ''}"


def _margin_text(rm: Dict[str, Any]) -> str:
    if not rm["swept"]:
        return "not swept"
    if rm["value"] is None:
        return "none (no delay of the sweep has every start converge)"
    return f"{_number(rm['value'], 's')}" + (" (a lower bound: every delay of the sweep converges)"
                                             if rm["lower_bound_only"] else "")


def _reprs() -> None:
    def simulation(s):
        o = s.outcome
        return (f"mskstab.Simulation({s.controller}, {len(s.t)} samples to t = {_number(s.t[-1], 's')}: {o.status}, "
                f"t_s(1 mm) = {_number(o.settling_time_1mm, 's')}, peak tension {_number(o.peak_tension, 'N')})")

    def roots(r):
        margin = _number(r.delay_margin, "s") if r.delay_margin is not None else (r.delay_margin_reason or "None")
        return (f"mskstab.RootsAnalysis({r.verdict}, spectral abscissa {_number(r.spectral_abscissa, '1/s')}, "
                f"delay margin {margin}, {len(r.roots)} roots)")

    def lk_map(r):
        finite = np.isfinite(r.max_delay)
        return (f"mskstab.LkMapAnalysis({len(r.c26)} points, delta > 0 at {int(np.sum(r.delta > 0))}, "
                f"largest admissible T {_number(np.max(r.max_delay[finite]) if finite.any() else None, 's')})")

    def chart(r):
        return f"mskstab.ChartAnalysis(fbff and fb charts: {', '.join(sorted(r.fbff))})"

    def potential(r):
        return f"mskstab.PotentialAnalysis(unique minimum at the target: {r.unique_minimum})"

    def potential_map(r):
        return (f"mskstab.PotentialMapAnalysis({len(r.maps)} map(s): "
                + "; ".join(f"{name}: unique minimum at {int(np.sum(m['unique_minimum']))} of {len(m['unique_minimum'])} targets"
                            for name, m in r.maps.items()) + ")")

    def basin(r):
        d = r.regional_delay_margin
        return (f"mskstab.BasinAnalysis({len(r.maps)} map(s) at T = "
                f"{', '.join(_number(m['delay'], digits=3) for m in r.maps)} s; regional delay margin "
                f"{_margin_text(r.summary['regional_delay_margin'])})")

    def tune(r):
        s = r.summary
        return (f"mskstab.TuneResult({s['status']}, converged={s['converged']}, gains {s['gains']}, "
                f"t_s(1 mm) = {_number(s['settling_time_1mm'], 's')}, peak tension {_number(s['peak_tension'], 'N')})")

    def tune_schedule(r):
        s = r.summary
        c = s["constant"]
        sch = s["schedule"]
        family = (f"error blend at e0 = {_number(1e3 * sch['error_scale'], 'mm')}" if sch["driven_by"] == "error"
                  else f"{len(sch['knots'])} knots")
        return (f"mskstab.ScheduleTuneResult({s['status']}, converged={s['converged']}, "
                f"{family}, t_s(1 mm) = {_number(s['settling_time_1mm'], 's')}, "
                f"peak tension {_number(s['peak_tension'], 'N')}; constant gains "
                f"{_number(c['settling_time_1mm'], 's')}, {_number(c['peak_tension'], 'N')})")

    def pareto(r):
        return (f"mskstab.ParetoFront({len(r.peak_max)} points: {int(np.sum(r.feasible))} feasible, "
                f"{int(np.sum(r.converged))} converged locally, {int(np.sum(r.bound_active))} at their bound)")

    def force(r):
        return f"mskstab.ForceDesignResult(k_e = {np.array2string(np.asarray(r.k_e), precision=4)} N)"

    for cls, fn in ((_core.Simulation, simulation), (_core.RootsAnalysis, roots), (_core.LkMapAnalysis, lk_map),
                    (_core.ChartAnalysis, chart), (_core.PotentialAnalysis, potential),
                    (_core.PotentialMapAnalysis, potential_map), (_core.BasinAnalysis, basin),
                    (_core.TuneResult, tune), (_core.ScheduleTuneResult, tune_schedule), (_core.ParetoFront, pareto),
                    (_core.ForceDesignResult, force)):
        cls.__repr__ = fn


def _grids() -> None:
    def lk_grid(self, name: str = "eta_over_delta") -> Grid:
        """A per-point array of the LK map (c26, c27, delta, eta, eta_over_delta, max_delay) as a Grid
        over the end point: values (ny, nx), NaN outside the workspace grid."""
        return to_grid(self.x, getattr(self, name), name)

    def basin_grid(self, name: str = "convergence_code", map: int = 0) -> Grid:
        """A per-cell array of map number `map` (by increasing delay) as a Grid over the start points
        (or targets): convergence_code (see convergence_names), settling_time_1mm [s], peak_tension
        [N], final_error [m], lk, ...; NaN where the map has no cell."""
        return _map_grid(self.maps[map], name)

    def potential_grid(self, name: str = "unique_minimum", map: Any = 0) -> Grid:
        """A per-target array (unique_minimum, v_d_positive, hessian_pd) of one map, by its name
        ('default', 'paper-printed', or another arm's name) or its index in `maps`, as a Grid."""
        m = self.maps[map] if isinstance(map, str) else list(self.maps.values())[map]
        return _map_grid(m, name)

    _core.LkMapAnalysis.grid = lk_grid
    _core.BasinAnalysis.grid = basin_grid
    _core.PotentialMapAnalysis.grid = potential_grid


def _dataframes() -> None:
    def frame(columns: Dict[str, Any]):
        try:
            import pandas as pd
        except ImportError as e:  # pandas is optional (Debian's python3-pandas)
            raise ImportError("to_dataframe() needs pandas (Debian: apt-get install python3-pandas)") from e
        return pd.DataFrame(columns)

    def simulation_frame(self):
        """The trajectory as a pandas DataFrame with the columns of trajectory.csv: t [s], x, y [m],
        theta<i> [rad], dtheta<i> [rad/s] (the array thetadot), alpha<i> [N]."""
        cols: Dict[str, Any] = {"t": self.t, "x": self.x[:, 0], "y": self.x[:, 1]}
        for name, a in (("theta", self.theta), ("dtheta", self.thetadot), ("alpha", self.alpha)):
            for i in range(a.shape[1]):
                cols[f"{name}{i + 1}"] = a[:, i]
        return frame(cols)

    def cells(m: Dict[str, Any]) -> Dict[str, Any]:
        cols: Dict[str, Any] = {"x": m["x"][:, 0], "y": m["x"][:, 1]}
        for k, v in m.items():
            if isinstance(v, np.ndarray) and v.ndim == 1 and v.shape[0] == cols["x"].shape[0]:
                cols[k] = v
        return cols

    def basin_frame(self):
        """Every cell of every map of the sweep, one row each, with its map's delay [s]."""
        import pandas as pd  # noqa: F401 (frame() says what to install)
        parts = []
        for m in self.maps:
            c = cells(m)
            c["delay"] = np.full(c["x"].shape[0], m["delay"])
            parts.append(frame(c))
        return pd.concat(parts, ignore_index=True) if parts else frame({})

    def lk_frame(self):
        """Every point of the LK map: x, y [m], theta1, theta2 [rad], c26, c27, delta, eta [N/m],
        eta_over_delta [1], max_delay [s]."""
        return frame({"x": self.x[:, 0], "y": self.x[:, 1], "theta1": self.theta[:, 0], "theta2": self.theta[:, 1],
                      "c26": self.c26, "c27": self.c27, "delta": self.delta, "eta": self.eta,
                      "eta_over_delta": self.eta_over_delta, "max_delay": self.max_delay})

    def pareto_frame(self):
        """The front's points: peak_max [N], kp, kv, gamma, settling_time_1mm [s], peak_tension [N],
        feasible, converged, bound_active, status."""
        return frame({k: getattr(self, k) for k in ("peak_max", "kp", "kv", "gamma", "settling_time_1mm",
                                                     "peak_tension", "feasible", "converged", "bound_active",
                                                     "status")})

    _core.Simulation.to_dataframe = simulation_frame
    _core.BasinAnalysis.to_dataframe = basin_frame
    _core.LkMapAnalysis.to_dataframe = lk_frame
    _core.ParetoFront.to_dataframe = pareto_frame


# The plots.py command that draws each result's figures from its files ("": it draws none).
_FIGURES: Dict[str, str] = {
    "Simulation": "simulation", "RootsAnalysis": "roots", "LkMapAnalysis": "lk_map", "ChartAnalysis": "charts",
    "PotentialAnalysis": "potential", "PotentialMapAnalysis": "potential_map", "BasinAnalysis": "basin",
    "TuneResult": "convergence", "ScheduleTuneResult": "schedule_design", "ParetoFront": "pareto",
    "ForceDesignResult": "design_force",
}


# The bound classes that pickle as Detached copies: the results and their Outcome.
_BOUND = tuple(getattr(_core, name) for name in list(_FIGURES) + ["Outcome"])


def _snapshot(value: Any) -> Any:
    """`value` with every bound result object in it replaced by its Detached copy."""
    if type(value) in _BOUND:
        return Detached._of(value)
    if isinstance(value, dict):
        return {k: _snapshot(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_snapshot(v) for v in value]
    return value


class Detached:
    """A result restored from a pickle (or made by ``copy.deepcopy``): the data of the result it was
    made from, without the library object behind it. It has the same attributes (numpy arrays,
    dicts, outcome, config), repr, ``grid()``, ``to_dataframe()`` and plotting functions, and
    ``save(out)`` writes the files the result wrote when it was pickled, byte for byte (figures
    are drawn from them). ``type(r).__name__`` is the result's class name; ``isinstance(r,
    mskstab.Detached)`` tells a restored result from a live one."""

    _classes: Dict[str, type] = {}

    def __init__(self, attributes: Dict[str, Any], files: Dict[str, bytes]):
        self.__dict__.update(attributes)
        self._files = files

    @classmethod
    def _class(cls, name: str) -> type:
        """The Detached class standing for the bound class `name`: its Python-level methods (repr,
        grid, to_dataframe) are the live class's own, so they cannot drift apart; its repr is the live
        object's."""
        if name not in cls._classes:
            live = getattr(_core, name)
            methods = {k: v for k, v in vars(live).items()
                       if isinstance(v, types.FunctionType) and k not in ("__reduce__", "__repr__")}
            if hasattr(live, "to_dict"):  # Outcome: its dict is kept as data
                methods["to_dict"] = lambda self: copy.deepcopy(self._dict)
            methods["__doc__"] = f"A {name} restored from a pickle (see mskstab.Detached).\n\n{live.__doc__}"
            methods["__module__"] = "mskstab"
            cls._classes[name] = type(name, (cls,), methods)
        return cls._classes[name]

    @classmethod
    def _of(cls, live: Any) -> "Detached":
        name = type(live).__name__
        attributes = {k: _snapshot(getattr(live, k)) for k in dir(type(live))
                      if isinstance(getattr(type(live), k), property)}
        attributes["_repr"] = repr(live)
        if hasattr(live, "to_dict"):
            attributes["_dict"] = live.to_dict()
        files: Dict[str, bytes] = {}
        if hasattr(live, "save"):
            with tempfile.TemporaryDirectory(prefix="mskstab-pickle-") as tmp:
                out = os.path.join(tmp, "out")
                live.save(out)
                for root, _, names in os.walk(out):
                    for f in names:
                        path = os.path.join(root, f)
                        rel = os.path.relpath(path, out)
                        if rel != ".mskstab-output":
                            with open(path, "rb") as fh:
                                files[rel] = fh.read()
        return cls._class(name)(attributes, files)

    def __repr__(self) -> str:
        return self._repr

    def __reduce__(self):
        state = {k: v for k, v in self.__dict__.items() if k != "_files"}
        return (_restore, (type(self).__name__, state, self._files))

    def save(self, out: Any, figures: bool = False, format: str = "png", dpi: int = 130) -> None:
        """Writes the files of the result this was pickled from into the directory `out` (whole or
        not at all), and with figures=True its figures in `format` at `dpi`, as its save() does."""
        if type(self) is Detached or not self._files:
            raise TypeError(f"{type(self).__name__} has no files to save")
        _core._write_output(os.fspath(out), self._files, _FIGURES[type(self).__name__], figures, format, dpi)


def _restore(name: str, attributes: Dict[str, Any], files: Dict[str, bytes]) -> Detached:
    return Detached._class(name)(attributes, files)


def _planar_arm(config: Any) -> Any:
    return _core.planar_arm(config)


def _reduce_planar_arm(self):
    if self.config.arm.mjcf:  # the configuration's TOML names the file, without the model read from it
        raise TypeError(f"a PlanarArm imported from arm.mjcf ({self.config.arm.mjcf!r}) does not pickle yet; "
                        "send the configuration's path and build it with mskstab.planar_arm there")
    return (_planar_arm, (self.config,))


def _pickling() -> None:
    """Every bound result pickles (and deep-copies) as its Detached copy: multiprocessing and joblib
    can return results from worker processes. A PlanarArm pickles as its configuration, from which
    it is rebuilt (the same arm: building it is cheap and deterministic); an imported one does not
    pickle yet."""
    def reduce(self):
        return Detached._of(self).__reduce__()

    for cls in _BOUND:
        cls.__reduce__ = reduce
    _core.PlanarArm.__reduce__ = _reduce_planar_arm


_LAYOUT: Dict[str, str] = {}


def _kind(key: str) -> str:
    """'section', 'array' (of tables), 'field' or '' (unknown), from the configuration's own list."""
    if not _LAYOUT:
        _LAYOUT.update(dict(_core._configuration_keys()))
    return _LAYOUT.get(key, "")


def _children(path: Sequence[str]) -> List[str]:
    """The names directly below a section path (keys absent by default, such as controller.ff.k_e,
    included); none below an array of tables, which is read and set whole."""
    _kind("")
    prefix = ".".join(path) + "." if path else ""
    out: List[str] = []
    for k in _LAYOUT:
        if k.startswith(prefix):
            name = k[len(prefix):].split(".", 1)[0]
            if name not in out:
                out.append(name)
    return out


class Section:
    """One section of a Config, by attribute: ``c.controller.delay`` reads a key (a nested section
    is another Section; a key absent by default reads None; an array of tables such as arm.links
    reads as a list of dicts, a copy), and ``c.controller.delay = 0.5`` sets it through the reader,
    as ``--set controller.delay=0.5`` does (validated; bad input raises InputError and changes
    nothing). An array of tables is set whole: ``c.arm.links = [{"length": 0.3, ...}, ...]``."""

    __slots__ = ("_config", "_path")

    def __init__(self, config: Any, path: Sequence[str]):
        object.__setattr__(self, "_config", config)
        object.__setattr__(self, "_path", tuple(path))

    def _table(self) -> Dict[str, Any]:
        d = self._config.to_dict()
        for p in self._path:
            d = d.get(p, {})
        return d

    def _key(self, name: str) -> str:
        if name.startswith("_"):
            raise AttributeError(name)
        key = ".".join(self._path + (name,))
        if _kind(key) == "":
            raise AttributeError(_unknown(key, _children(self._path)))
        return key

    def __getattr__(self, name: str) -> Any:
        key = self._key(name)
        if _kind(key) == "section":
            return Section(self._config, self._path + (name,))
        v = self._table().get(name)
        return ([] if v is None else v) if _kind(key) == "array" else v

    def __setattr__(self, name: str, value: Any) -> None:
        from ._calls import toml_value
        key = self._key(name)
        if _kind(key) == "section":
            raise AttributeError(f"{key} is a section; set its keys ({key}.<key> = value)")
        self._config.apply([f"{key}={toml_value(value, key)}"])

    def __dir__(self) -> List[str]:
        return _children(self._path)

    def __reduce__(self):  # copies and pickles as a view of the same (copied) configuration
        return (Section, (self._config, self._path))

    def to_dict(self) -> Dict[str, Any]:
        return self._table()

    def __repr__(self) -> str:
        return f"mskstab.Config section [{'.'.join(self._path)}]: {self._table()}"


def _unknown(key: str, known: List[str]) -> str:
    import difflib
    near = difflib.get_close_matches(key.rsplit(".", 1)[-1], known, n=1)
    parent = key.rsplit(".", 1)[0] + "." if "." in key else ""
    return f"no key {key}" + (f"; did you mean {parent}{near[0]}?" if near else "")


def _config_attributes() -> None:
    root = lambda self: Section(self, ())  # noqa: E731
    _core.Config.__getattr__ = lambda self, name: root(self).__getattr__(name)

    def setattr_(self, name: str, value: Any) -> None:
        if _kind(name):
            root(self).__setattr__(name, value)
        else:
            object.__setattr__(self, name, value)

    _core.Config.__setattr__ = setattr_
    _core.Config.__dir__ = lambda self: sorted(set(object.__dir__(self)) | set(_children(())))


def install() -> None:
    _config_attributes()
    _reprs()
    _grids()
    _dataframes()
    _pickling()
