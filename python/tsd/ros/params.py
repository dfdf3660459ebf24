"""Parsing of the nodes' private parameters (``_goal:=X,Y`` and friends), with errors that name
the parameter: a node that is given a bad value says so and exits, it never guesses."""

from __future__ import annotations

import math
from typing import Any


class ParamError(ValueError):
    """A node's parameter is missing or malformed."""


def point(name: str, value: Any, prefix: str = "_") -> tuple[float, float]:
    """``"X,Y"`` (or a list of two numbers) as a finite point. Errors name the parameter as
    ``{prefix}{name}`` (``_goal`` for a ROS 1 private param, ``goal`` for a ROS 2 one)."""
    name = prefix + name
    if isinstance(value, str):
        parts = value.replace("(", "").replace(")", "").split(",")
    elif isinstance(value, (list, tuple)):
        parts = list(value)
    else:
        raise ParamError(f"{name}:={value!r}: expected X,Y in metres, e.g. {name}:=3.5,1.0")
    if len(parts) != 2:
        raise ParamError(f"{name}:={value!r}: expected two numbers X,Y")
    try:
        x, y = float(parts[0]), float(parts[1])
    except (TypeError, ValueError):
        raise ParamError(f"{name}:={value!r}: X and Y must be numbers") from None
    if not (math.isfinite(x) and math.isfinite(y)):
        raise ParamError(f"{name}:={value!r}: X and Y must be finite")
    return (x, y)


def number(name: str, value: Any, lo: float | None = None, prefix: str = "_") -> float:
    """A finite number, at least ``lo`` when given."""
    name = prefix + name
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParamError(f"{name}:={value!r}: expected a number") from None
    if not math.isfinite(v) or (lo is not None and v < lo):
        raise ParamError(f"{name}:={value!r}: must be a finite number of at least {lo}")
    return v


def flag(name: str, value: Any) -> bool:
    """A boolean (``true``/``false``, ``1``/``0``)."""
    if isinstance(value, bool):
        return value
    if isinstance(value, (int, float)) and value in (0, 1):
        return bool(value)
    if isinstance(value, str) and value.lower() in ("true", "false", "1", "0", "yes", "no"):
        return value.lower() in ("true", "1", "yes")
    raise ParamError(f"_{name}:={value!r}: expected true or false")


def choice(name: str, value: Any, options: tuple[str, ...], prefix: str = "_") -> str:
    """One of ``options``."""
    name = prefix + name
    if value not in options:
        raise ParamError(f"{name}:={value!r}: expected one of {', '.join(options)}")
    return str(value)


def _realistic_box_filter() -> tuple[float, float]:
    """The ``realistic`` set's filter gains, read from the native core (their one source)."""
    import json

    from tsd import _tsd

    s = json.loads(_tsd.resolve_env_config("{}", perturb="realistic"))["sensing"]
    return (float(s["box_filter_alpha"]), float(s["box_filter_beta"]))


#: The box filter's gains of ``_box_filter:=on``: the ``realistic`` set's (``tsd_sim::sensing``).
BOX_FILTER_ON = _realistic_box_filter()


def box_filter(name: str, value: Any, prefix: str = "_") -> tuple[float, float] | None:
    """``off`` (no filter), ``on`` (:data:`BOX_FILTER_ON`) or ``ALPHA,BETA`` with ALPHA in
    (0, 1] and BETA in [0, 1]: the α-β filter on the box's observed position."""
    full = prefix + name
    if value is None or (isinstance(value, bool) and not value):
        return None
    if isinstance(value, bool):
        return BOX_FILTER_ON
    if isinstance(value, str) and value.strip().lower() in ("off", "false", "none", ""):
        return None
    if isinstance(value, str) and value.strip().lower() in ("on", "true"):
        return BOX_FILTER_ON
    parts = value.split(",") if isinstance(value, str) else list(value)
    if len(parts) != 2:
        raise ParamError(f"{full}:={value!r}: expected off, on or ALPHA,BETA (e.g. 0.3,0.05)")
    try:
        a, b = float(parts[0]), float(parts[1])
    except (TypeError, ValueError):
        raise ParamError(f"{full}:={value!r}: ALPHA and BETA must be numbers") from None
    if not (math.isfinite(a) and 0.0 < a <= 1.0):
        raise ParamError(f"{full}:={value!r}: ALPHA must be in (0, 1]")
    if not (math.isfinite(b) and 0.0 <= b <= 1.0):
        raise ParamError(f"{full}:={value!r}: BETA must be in [0, 1]")
    return (a, b)
