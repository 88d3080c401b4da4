"""The analyses as Python functions: the bound calls of ``mskstab._core`` with keyword shortcuts.

Every analysis takes ``config`` and ``overrides`` (as ``--config`` and ``--set``), its own options
(``controller=``, ``threads=``, ...) and the shortcuts below, each of which is one ``--set`` of the
configuration: ``simulate(delay=0.5, kp=20)`` is ``simulate(overrides=["controller.delay=0.5",
"controller.fbff.kp=20"])``. A shortcut goes through the same reader as ``--set``, so it gets the
same validation and messages; an unknown keyword raises TypeError naming the closest one.
"""
from __future__ import annotations

import difflib
import functools
import inspect
import json
import math
import re
from typing import Any, Callable, Dict, List, Sequence

from . import _core

# shortcut -> configuration key; "{kind}" is the controller's gains table (fbff, ff or fb).
SHORTCUTS: Dict[str, str] = {
    "delay": "controller.delay",            # T, camera delay [s]
    "kp": "controller.{kind}.kp",           # position gain Kp [N/m] (one number: Kp = kp I)
    "kv": "controller.{kind}.kv",           # velocity gain Kv [N s/m]
    "gamma": "controller.{kind}.gamma",     # internal-force level gamma [N]
    "clamp": "controller.clamp",            # clamp tensions to [0, tension_max]
    "tension_max": "controller.tension_max",  # upper tension limit [N]
    "x0": "scenario.x0",                    # start end point [m]
    "x_d": "scenario.x_d",                  # target end point [m]
    "t_final": "scenario.t_final",          # simulated time [s]
    "method": "solver.method",              # "rk4" or "dopri5"
    "arm": "arm.preset",                    # "paper", "two-link-4", "two-link-8", "three-link-10"
}


def toml_value(value: Any, key: str) -> str:
    """One Python value as the TOML text of a ``--set key=value``: numbers (numpy's too), bools,
    strings, lists and arrays of them, and dicts as inline tables (an element of [[arm.links]])."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        value = value.tolist()  # numpy scalars and arrays (0-d too) as Python values
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, (int, float)):
        v = float(value)
        if math.isnan(v):
            raise _core.InputError(f"Invalid option: {key} = nan; it must be a number.")
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(value) if isinstance(value, int) else repr(v)
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {toml_value(v, f'{key}.{k}')}" for k, v in value.items()) + "}"
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(toml_value(v, key) for v in value) + "]"
    raise TypeError(f"{key}: {value!r} is not a number, a bool, a string, a dict or a list of them")


def _kind(config: Any, overrides: Sequence[str], controller: str | None) -> str:
    if controller is not None:
        return controller
    c = config if isinstance(config, _core.Config) else _core.Config(config, list(overrides))
    if overrides and isinstance(config, _core.Config):
        c = c.with_overrides(list(overrides))
    return c.to_dict()["controller"]["kind"]


def shortcut_overrides(config: Any, overrides: Sequence[str], shortcuts: Dict[str, Any],
                       controller: str | None = None) -> List[str]:
    """The ``--set`` strings of the shortcuts given (the controller's gains for kp, kv, gamma)."""
    out = list(overrides)
    kind = None
    for name, value in shortcuts.items():
        key = SHORTCUTS[name]
        if "{kind}" in key:
            kind = kind or _kind(config, overrides, controller)
            key = key.format(kind=kind)
        out.append(f"{key}={toml_value(value, key)}")
    return out


def _own_keywords(fn: Callable) -> List[str]:
    """The keyword-only options of a bound call, from its pybind11 signature line."""
    first = (fn.__doc__ or "").split("\n", 1)[0]
    star = first.find("*,")
    if star < 0:
        return []
    return re.findall(r"(\w+):", first[star:first.rfind(")")])


def _signature(own: List[str], fn: Callable) -> inspect.Signature:
    P = inspect.Parameter
    params = [P("config", P.POSITIONAL_OR_KEYWORD, default=None),
              P("overrides", P.POSITIONAL_OR_KEYWORD, default=())]
    params += [P(k, P.KEYWORD_ONLY, default=None) for k in own]
    params += [P(k, P.KEYWORD_ONLY, default=None) for k in SHORTCUTS if k not in own]
    ret = re.search(r"-> ([\w.]+)", (fn.__doc__ or "").split("\n", 1)[0].replace("mskstab._core.", "mskstab."))
    return inspect.Signature(params, return_annotation=ret.group(1) if ret else inspect.Signature.empty)


def with_shortcuts(fn: Callable) -> Callable:
    """The bound call ``fn`` taking the keyword shortcuts too (and a TypeError naming the closest
    keyword for an unknown one)."""
    own = _own_keywords(fn)

    @functools.wraps(fn)
    def call(config: Any = None, overrides: Sequence[str] = (), **kwargs: Any):
        if isinstance(overrides, str):
            raise TypeError(f"{fn.__name__}(): overrides must be a list of 'key=value' strings, not one string")
        options = {k: v for k, v in kwargs.items() if k in own and v is not None}
        shortcuts = {k: v for k, v in kwargs.items() if k in SHORTCUTS and k not in own and v is not None}
        for k in kwargs:
            if k not in own and k not in SHORTCUTS:
                near = difflib.get_close_matches(k, own + list(SHORTCUTS), n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise TypeError(f"{fn.__name__}() got an unexpected keyword argument {k!r}{hint} "
                                f"(options: {', '.join(own) or 'none'}; shortcuts: {', '.join(SHORTCUTS)})")
        if shortcuts:
            overrides = shortcut_overrides(config, overrides, shortcuts, options.get("controller"))
        return fn(config, list(overrides), **options)

    call.__signature__ = _signature(own, fn)  # type: ignore[attr-defined]
    call.__doc__ = (fn.__doc__ or "") + (
        "\n\nKeyword shortcuts (each one --set of the configuration): "
        + ", ".join(f"{k} -> {v}" for k, v in SHORTCUTS.items()) + ".")
    call.__module__ = "mskstab"
    return call


ANALYSES = ("inspect", "simulate", "roots", "lk_map", "chart", "potential", "potential_map", "basin", "tune",
            "tune_schedule", "pareto", "design_force")
