"""Options and choices shared by several subcommands, built from coopid's registries."""

from __future__ import annotations

import argparse

from ..defaults import CONTROL_PERIOD
from ..presets import preset_names
from ..spec import BASE_MODES
from .argtypes import integer, real

__all__ = ["add_plant_options", "add_system_options", "control_period", "finite", "int_at_least", "nonnegative",
           "plant_from_args", "positive"]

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


def _push(text: str) -> tuple[float, tuple[float, ...], float]:
    """``START:WRENCH:DURATION``, the wrench's numbers separated by commas."""
    try:
        start, wrench, duration = text.split(":")
        return float(start), tuple(float(x) for x in wrench.split(",")), float(duration)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected START:WRENCH:DURATION such as 0.5:20,0,0:0.05, got {text!r}") from None


def add_plant_options(parser: argparse.ArgumentParser) -> None:
    """The plant's differences from the system's own model (coopid.Plant): payload, friction, delay, push."""
    parser.add_argument("--payload-mass-scale", type=positive, default=1.0, metavar="FACTOR",
                        help="the simulated object's mass and rotational inertia times FACTOR, the controller "
                             "keeping the system's own model (1: as modelled; see coopid.Plant)")
    parser.add_argument("--damping", choices=("none", "urdf"), default="none",
                        help="the simulated arm joints' viscous damping: none (the default, as the controller's "
                             "model) or the URDF's <dynamics damping>")
    parser.add_argument("--friction", choices=("none", "urdf"), default="none",
                        help="the simulated arm joints' Coulomb friction (smoothed over 0.05 rad/s): none or "
                             "the URDF's")
    parser.add_argument("--delay", type=int_at_least(0), default=0, metavar="PERIODS",
                        help="the simulated actuators' delay in whole control periods (0)")
    parser.add_argument("--push", type=_push, default=None, metavar="START:WRENCH:DURATION",
                        help="push the simulated object: the wrench (fx,fy,mz planar; 6 values spatial) in world "
                             "axes at its centre, from START for DURATION [s], e.g. 0.5:20,0,0:0.05")


def plant_from_args(system, args: argparse.Namespace):
    """The :class:`coopid.Plant` the plant options ask for, or None when the plant is the model."""
    if (args.payload_mass_scale == 1.0 and args.damping == "none" and args.friction == "none" and not args.delay
            and args.push is None):
        return None
    from ..plant import Plant

    push = None if args.push is None else (args.push[1], args.push[0], args.push[2])
    return Plant(system, payload_mass_scale=args.payload_mass_scale, damping=args.damping, friction=args.friction,
                 delay=args.delay, push=push)
