"""Options and choices shared by several subcommands, built from coopid's registries."""

from __future__ import annotations

import argparse

from ..defaults import CONTROL_PERIOD
from ..presets import preset_names
from ..spec import BASE_MODES
from .argtypes import integer, real

__all__ = ["add_system_options", "control_period", "finite", "int_at_least", "nonnegative", "positive"]

positive = real(0, strict=True)
nonnegative = real(0)
finite = real()


def int_at_least(low: int):
    """An argparse type for an integer >= ``low``."""
    return integer(low)


def control_period(text: str) -> float | str | None:
    """``step`` (once per integration step, held), ``continuous`` (every stage) or a period [s]."""
    if text in ("step", "continuous"):
        return CONTROL_PERIOD if text == "step" else None
    return positive(text)


def add_system_options(parser: argparse.ArgumentParser) -> None:
    """``--system`` (a preset or a system file) and ``--base`` (a base mode)."""
    # Checked by load_system (not argparse choices), so an unknown name gets coopid's own
    # one-line error listing the presets, and a bad system file a one-line SpecError.
    parser.add_argument("--system", default="paper", metavar="PRESET|FILE.toml",
                        help=f"system preset ({', '.join(preset_names())}) or the path of a system "
                             "file (.toml, see docs/own-robot.md) (default: paper)")
    parser.add_argument("--base", default="fixed", choices=BASE_MODES, help="base mode (default: fixed)")
