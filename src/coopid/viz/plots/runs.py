"""A run as the figures read it: a result or its folder, its one-line label, its input groups."""

from __future__ import annotations

import os
from typing import Any

import numpy as np

from ...exceptions import InvalidArgument
from ...results import SimulationResult

__all__ = ["as_result", "input_groups", "run_label"]

_BASES = {"fixed": "fixed base", "floating": "free-floating base", "flying": "free-flying base"}


def as_result(result: SimulationResult | str | os.PathLike) -> SimulationResult:
    """The result itself, or the one saved in a result folder.

    Args:
        result: A result, or the path of a result folder.

    Returns:
        The result, with at least one sample.

    Raises:
        InvalidArgument: ``result`` is empty or neither a result nor a path.
        ResultFormatError: ``result`` is a path that holds no readable result.
    """
    if isinstance(result, (str, os.PathLike)):
        result = SimulationResult.load(result)
    if not isinstance(result, SimulationResult):
        raise InvalidArgument("result", type(result).__name__,
                              "a coopid SimulationResult or the path of a result folder")
    if len(result.t) == 0:
        raise InvalidArgument("result", "a result without samples", "a result with at least one sample")
    return result


def _gains_text(meta: dict) -> str:
    ctrl = meta.get("controller")
    gains = ctrl.get("gains") if isinstance(ctrl, dict) else None
    if not isinstance(gains, dict):
        return ""

    def fmt(v: Any) -> str:
        vals = np.atleast_1d(np.asarray(v, float))
        return f"{vals[0]:g}" if np.all(vals == vals[0]) else "(" + ", ".join(f"{x:g}" for x in vals) + ")"

    parts = [f"{k} {fmt(gains[k])}" for k in ("kp", "kd") if k in gains]
    base = [f"{k[5:]} {fmt(gains[k])}" for k in ("base_kp", "base_kd") if k in gains]
    if base and meta.get("system", {}).get("base") == "flying":
        parts.append("base " + ", ".join(base))
    return ", ".join(parts)


def run_label(result: SimulationResult) -> str:
    """The run in one line, as the figure titles name it.

    Args:
        result: A simulation result.

    Returns:
        For example "system 'paper', free-floating base, kp 16, kd 10"; a free-flying base
        adds its station-keeping gains, a plant that differs from the model its first
        difference ("; plant: object 3 kg (model 2 kg)"), a diverged run "- diverged at ... s".
    """
    sys_ = result.meta.get("system", {})
    base = sys_.get("base", "?")
    text = f"system {sys_.get('name', '?')!r}, {_BASES.get(base, f'{base} base')}"
    gains = _gains_text(result.meta)
    if gains:
        text += ", " + gains
    plant = result.meta.get("plant")
    if isinstance(plant, dict):  # a plant that differs from the controller's model (coopid.Plant)
        from ...plant import differences_text

        parts = differences_text(plant).split("; ")
        if parts != ["as modelled"]:
            text += f"; plant: {parts[0]}" + (f" (+{len(parts) - 1} more)" if len(parts) > 1 else "")
    if result.diverged:
        text += f" - diverged at {result.t[-1]:.3f} s"
    return text


def input_groups(r: SimulationResult) -> list[tuple[str, list[int]]]:
    """The run's input groups (name, input columns): the arms first, then the base.

    Args:
        r: A simulation result; without ``meta["system"]["input_groups"]`` all inputs form
            one group "inputs".

    Returns:
        (group name, column indices into ``joint_torque``) pairs.
    """
    groups = r.meta["system"].get("input_groups") or {"inputs": list(range(r.joint_torque.shape[1]))}
    items = [(k, [int(i) for i in v]) for k, v in groups.items()]
    return [g for g in items if g[0] != "base"] + [g for g in items if g[0] == "base"]
