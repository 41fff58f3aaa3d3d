"""Validation helpers used at the public boundary.

Each helper raises :class:`~caranx.errors.ParameterError` with a message that names the
parameter, the rule and the value received.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from typing import Any

from caranx.errors import ParameterError


def _fmt(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return repr(value)


def finite(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float, or raise if it is not a finite real number."""
    if isinstance(value, bool):
        raise ParameterError(f"{name} must be a finite number{_u(unit)}, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a finite number{_u(unit)}, got {_fmt(value)}"
        ) from None
    if not math.isfinite(x):
        raise ParameterError(f"{name} must be a finite number{_u(unit)}, got {_fmt(x)}")
    return x


def _u(unit: str) -> str:
    return f" ({unit})" if unit else ""


def positive(name: str, value: Any, unit: str = "") -> float:
    """Return a finite float ``> 0``."""
    x = finite(name, value, unit)
    if x <= 0:
        raise ParameterError(f"{name} must be > 0{' ' + unit if unit else ''}, got {_fmt(x)}")
    return x


def non_negative(name: str, value: Any, unit: str = "") -> float:
    """Return a finite float ``>= 0``."""
    x = finite(name, value, unit)
    if x < 0:
        raise ParameterError(f"{name} must be >= 0{' ' + unit if unit else ''}, got {_fmt(x)}")
    return x


def in_range(
    name: str, value: Any, lo: float, hi: float, unit: str = "", *, closed: bool = True
) -> float:
    """Return a finite float within ``[lo, hi]`` (or ``(lo, hi)`` when not closed)."""
    x = finite(name, value, unit)
    ok = lo <= x <= hi if closed else lo < x < hi
    if not ok:
        br = ("[", "]") if closed else ("(", ")")
        raise ParameterError(
            f"{name} must be in {br[0]}{lo:g}, {hi:g}{br[1]}{' ' + unit if unit else ''}, "
            f"got {_fmt(x)}"
        )
    return x


def integer(name: str, value: Any, *, minimum: int | None = None) -> int:
    """Return an ``int`` (bools and non-integral floats are refused)."""
    if isinstance(value, bool) or not isinstance(value, (int,)):
        if isinstance(value, float) and value.is_integer():
            value = int(value)
        else:
            raise ParameterError(f"{name} must be an integer, got {_fmt(value)}")
    if minimum is not None and value < minimum:
        raise ParameterError(f"{name} must be >= {minimum}, got {value}")
    return int(value)


def choice(name: str, value: Any, options: Iterable[str]) -> str:
    """Return ``value`` if it is one of ``options``."""
    opts = list(options)
    if value not in opts:
        raise ParameterError(f"{name} must be one of {', '.join(map(str, opts))}; got {value!r}")
    return str(value)


def float_tuple(name: str, values: Sequence[Any], unit: str = "") -> tuple[float, ...]:
    """Return a tuple of finite floats."""
    if isinstance(values, (str, bytes)):
        raise ParameterError(f"{name} must be a sequence of numbers, got {values!r}")
    try:
        items = list(values)
    except TypeError:
        raise ParameterError(f"{name} must be a sequence of numbers, got {_fmt(values)}") from None
    return tuple(finite(f"{name}[{i}]", v, unit) for i, v in enumerate(items))
