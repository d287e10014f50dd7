"""Argument types for the command line: numbers checked where they are parsed, so a bad value
is reported with its flag (``argument --mu: expected a number >= 0, got 'nan'``)."""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable


def _number(text: str, kind: type, test: Callable[[float], bool], expected: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}") from None
    if not (math.isfinite(value) and test(value)):
        raise argparse.ArgumentTypeError(f"expected {expected}, got {text!r}")
    return float(value) if kind is float else value


def finite_float(text: str) -> float:
    """Any finite number.

    >>> finite_float("-1.5")
    -1.5
    """
    return _number(text, float, lambda v: True, "a finite number")


def nonnegative_float(text: str) -> float:
    """A finite number >= 0 (NaN and inf refused).

    >>> nonnegative_float("0")
    0.0
    """
    return _number(text, float, lambda v: v >= 0, "a number >= 0")


def positive_float(text: str) -> float:
    """A finite number > 0."""
    return _number(text, float, lambda v: v > 0, "a number > 0")


def positive_int(text: str) -> int:
    """A whole number >= 1."""
    return int(_number(text, int, lambda v: v >= 1, "a whole number >= 1"))


def nonnegative_int(text: str) -> int:
    """A whole number >= 0 (seeds)."""
    return int(_number(text, int, lambda v: v >= 0, "a whole number >= 0"))


def int_at_least(low: int) -> Callable[[str], int]:
    """A whole number >= ``low``."""

    def parse(text: str) -> int:
        return int(_number(text, int, lambda v: v >= low, f"a whole number >= {low}"))

    parse.__name__ = f"int_at_least_{low}"
    return parse


def port_number(text: str) -> int:
    """A TCP port, 1-65535.

    >>> port_number("9090")
    9090
    """
    return int(_number(text, int, lambda v: 1 <= v <= 65535, "a port number 1-65535"))


def port_or_any(text: str) -> int:
    """A TCP port to listen on, 1-65535, or 0 for any free one."""
    return int(_number(text, int, lambda v: 0 <= v <= 65535, "a port number 0-65535"))
