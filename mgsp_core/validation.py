"""Input errors and the checks that raise them: one exception and one checking style.

Every check takes the field's name and its value and raises :class:`InputError` with one
message naming the field, its value and what is allowed (``"restitution = 1.5: must lie
in (0, 1]"``). Configuration dataclasses, sweep settings, excitation generators and the
command line all check their inputs with these functions; the command line turns an
:class:`InputError` into one line on stderr and exit status 2.
"""

from __future__ import annotations

import math
import numbers
from typing import Any

__all__ = ["InputError", "fail", "check_finite", "check_positive", "check_non_negative",
           "check_range", "check_integer", "check_choice"]


class InputError(ValueError):
    """Bad input: the message names the field, its value and what is allowed."""


def fail(name: str, value: Any, allowed: str) -> None:
    """Raise :class:`InputError` for field `name` holding `value`; `allowed` says what is allowed."""
    raise InputError(f"{name} = {value!r}: {allowed}")


def _is_real(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def check_finite(name: str, value: Any) -> float:
    """`value` as a float if it is a finite real number."""
    if not _is_real(value) or not math.isfinite(value):
        fail(name, value, "must be a finite number")
    return float(value)


def check_positive(name: str, value: Any) -> float:
    """`value` as a float if it is a finite number > 0."""
    if check_finite(name, value) <= 0:
        fail(name, value, "must be > 0")
    return float(value)


def check_non_negative(name: str, value: Any) -> float:
    """`value` as a float if it is a finite number >= 0."""
    if check_finite(name, value) < 0:
        fail(name, value, "must be >= 0")
    return float(value)


def check_range(name: str, value: Any, lo: float, hi: float, lo_open: bool = False,
                hi_open: bool = False) -> float:
    """`value` as a float if it lies in the interval from `lo` to `hi` (ends open or closed)."""
    v = check_finite(name, value)
    if (v <= lo if lo_open else v < lo) or (v >= hi if hi_open else v > hi):
        fail(name, value, f"must lie in {'(' if lo_open else '['}{lo:g}, {hi:g}{')' if hi_open else ']'}")
    return v


def check_integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """`value` as an int if it is an integer in [lo, hi] (no upper bound when hi is None)."""
    if not isinstance(value, numbers.Integral) or isinstance(value, bool):
        fail(name, value, "must be an integer")
    if value < lo or (hi is not None and value > hi):
        fail(name, value, f"must be an integer in [{lo}, {hi if hi is not None else 'inf'}]")
    return int(value)


def check_choice(name: str, value: Any, choices) -> Any:
    """`value` if it is one of `choices`."""
    if value not in choices:
        fail(name, value, f"choose from {', '.join(map(str, choices))}")
    return value
