"""Argument types for the command line: numbers checked where they enter.

``real(...)`` and ``integer(...)`` build argparse ``type=`` callables whose error messages
say what was expected; argparse turns them into a one-line usage error naming the option.
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Callable

__all__ = ["real", "integer"]


def real(minimum: float | None = None, *, strict: bool = False, what: str = "number") -> Callable[[str], float]:
    """A finite float, at least ``minimum`` (greater than it when ``strict``)."""
    if minimum is None:
        bound = "a finite"
    elif minimum == 0:
        bound = "a positive finite" if strict else "a non-negative finite"
    else:
        bound = f"a finite {'>' if strict else '>='} {minimum:g}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a {what}, got {text!r}") from None
        ok = math.isfinite(value) and (minimum is None or (value > minimum if strict else value >= minimum))
        if not ok:
            raise argparse.ArgumentTypeError(f"expected {bound} {what}, got {text!r}")
        return value

    return parse


def integer(minimum: int | None = None, maximum: int | None = None, *, what: str = "integer") -> Callable[[str], int]:
    """An int in ``[minimum, maximum]`` (either end open when None)."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an {what}, got {text!r}") from None
        if (minimum is not None and value < minimum) or (maximum is not None and value > maximum):
            span = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"
            raise argparse.ArgumentTypeError(f"expected an {what} {span}, got {value}")
        return value

    return parse
