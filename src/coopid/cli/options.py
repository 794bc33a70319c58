"""Options and choices shared by several subcommands, built from coopid's registries."""

from __future__ import annotations

import argparse
import math
from typing import Any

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


def _noise(text: str) -> tuple[float, float]:
    """``SIGMA`` (q and v alike) or ``SIGMA_Q,SIGMA_V``."""
    try:
        values = [float(x) for x in text.split(",")]
    except ValueError:
        values = []
    if len(values) == 1:
        values *= 2
    if len(values) != 2 or not all(math.isfinite(x) and x >= 0 for x in values):
        raise argparse.ArgumentTypeError(f"expected SIGMA or SIGMA_Q,SIGMA_V (finite, >= 0), got {text!r}")
    return values[0], values[1]


def _named(kind: str, size: int):
    """An argparse type for ``LINK=VALUE`` (``size`` numbers separated by commas)."""

    def parse(text: str) -> tuple[str, Any]:
        name, _, value = text.partition("=")
        try:
            numbers = [float(x) for x in value.split(",")]
        except ValueError:
            numbers = []
        if not name or len(numbers) != size:
            example = "arm1_link2=1.2" if size == 1 else "arm1_link2=0.01,0,0"
            raise argparse.ArgumentTypeError(f"expected LINK={kind} such as {example}, got {text!r}")
        return name, numbers[0] if size == 1 else tuple(numbers)

    return parse


def add_plant_options(parser: argparse.ArgumentParser) -> None:
    """The plant's differences from the system's own model (coopid.Plant): bodies, friction, drives, noise, pushes."""
    group = parser.add_argument_group("plant", "how the simulated robot differs from the controller's model "
                                               "(coopid.Plant; docs/plant.md)")
    group.add_argument("--payload-mass-scale", type=positive, default=1.0, metavar="FACTOR",
                       help="the simulated object's mass and rotational inertia times FACTOR, the controller "
                            "keeping the system's own model (1: as modelled)")
    group.add_argument("--body-mass-scale", type=_named("FACTOR", 1), action="append", default=[],
                       metavar="LINK=FACTOR", help="a link's mass and rotational inertia times FACTOR, the link "
                                                   "named as in the URDF (repeatable)")
    group.add_argument("--body-com-offset", type=_named("X,Y,Z", 3), action="append", default=[],
                       metavar="LINK=X,Y,Z", help="a link's centre of mass moved [m], in its frame (repeatable)")
    group.add_argument("--damping", choices=("none", "urdf"), default="none",
                       help="the simulated arm joints' viscous damping: none (the default, as the controller's "
                            "model) or the URDF's <dynamics damping>")
    group.add_argument("--friction", choices=("none", "urdf"), default="none",
                       help="the simulated arm joints' Coulomb friction (smoothed over 0.05 rad/s): none or "
                            "the URDF's")
    group.add_argument("--delay", type=int_at_least(0), default=0, metavar="PERIODS",
                       help="the simulated actuators' delay in whole control periods (0)")
    group.add_argument("--quantisation", type=nonnegative, default=0.0, metavar="STEP",
                       help="the applied inputs rounded to whole STEPs [N m] (0: not quantised)")
    group.add_argument("--noise", type=_noise, default=None, metavar="SIGMA[,SIGMA_V]",
                       help="Gaussian noise on the q and v the controller reads: one standard deviation for both, "
                            "or SIGMA_Q,SIGMA_V [rad or m; rad/s or m/s]")
    group.add_argument("--noise-seed", type=int_at_least(0), default=0, metavar="SEED",
                       help="seed of the noise (0)")
    group.add_argument("--push", type=_push, action="append", default=[], metavar="START:WRENCH:DURATION",
                       help="push the simulated object: the wrench (fx,fy,mz planar; 6 values spatial) in world "
                            "axes at its centre, from START for DURATION [s], e.g. 0.5:20,0,0:0.05 (repeatable)")
    group.add_argument("--base-push", type=_push, action="append", default=[], metavar="START:WRENCH:DURATION",
                       help="push a floating or flying base likewise, at its frame (repeatable)")


def plant_from_args(system, args: argparse.Namespace):
    """The :class:`coopid.Plant` the plant options ask for, or None when the plant is the model."""
    bodies: dict[str, dict[str, Any]] = {}
    for name, factor in args.body_mass_scale:
        bodies.setdefault(name, {})["mass_scale"] = factor
    for name, offset in args.body_com_offset:
        bodies.setdefault(name, {})["com_offset"] = offset
    kwargs = {"payload_mass_scale": args.payload_mass_scale, "bodies": bodies or None, "damping": args.damping,
              "friction": args.friction, "delay": args.delay, "quantisation": args.quantisation or None,
              "noise": args.noise, "noise_seed": args.noise_seed,
              "push": [(w, start, duration) for start, w, duration in args.push] or None,
              "base_push": [(w, start, duration) for start, w, duration in args.base_push] or None}
    from ..plant import Plant

    plant = Plant(system, **kwargs)
    return plant if plant.differs else None
