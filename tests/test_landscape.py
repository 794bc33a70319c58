"""The fitness landscape figure: contour panels over a log grid, marked gains, atomic saving."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid

pytest.importorskip("matplotlib")

from coopid.viz.plots.landscape import fitness_landscape, save_figure  # noqa: E402

KP, KD = np.logspace(0, 5, 6), np.logspace(-1, 3, 5)


def _bowl(shift: float) -> np.ndarray:
    K, D = np.meshgrid(np.log10(KP), np.log10(KD))
    f = 1 + (K - 2 - shift) ** 2 + (D - 1) ** 2
    f[-1, -1] = math.inf  # a diverged rollout
    return f


def test_two_panels_with_marks():
    from matplotlib.figure import Figure

    marks = {"a": {"paper": [(42950.8, 312.9)], "HEA": [(70.0, 10.0), (80.0, 11.0)]}}
    fig = fitness_landscape(KP, KD, {"a": _bowl(0), "b": _bowl(1)}, marks, title="t")
    assert isinstance(fig, Figure)
    panels = [ax for ax in fig.axes if ax.get_title() in ("a", "b")]
    assert len(panels) == 2 and all(ax.get_xscale() == "log" and ax.get_yscale() == "log" for ax in panels)
    lines = {ln.get_label(): ln for ln in panels[0].get_lines()}
    assert set(lines) == {"paper", "HEA"} and len(lines["HEA"].get_xdata()) == 2
    assert panels[0].get_xlim() == pytest.approx((KP[0], KP[-1]))


def test_draws_into_given_axes_and_checks_shapes(tmp_path):
    from matplotlib.figure import Figure

    own = Figure()
    axes = own.subplots(1, 2)
    assert fitness_landscape(KP, KD, {"a": _bowl(0), "b": _bowl(1)}, axes=axes) is own
    with pytest.raises(coopid.InvalidArgument):
        fitness_landscape(KP, KD, {"a": _bowl(0)[:, :3]})
    with pytest.raises(coopid.InvalidArgument):
        fitness_landscape(KP, KD, {"a": _bowl(0), "b": _bowl(1)}, axes=axes[:1])
    files = save_figure(own, tmp_path / "sub" / "land", ("png", "svg"))
    assert [f.name for f in files] == ["land.png", "land.svg"]
    assert all(f.stat().st_size > 1000 for f in files)
    assert sorted(p.name for p in (tmp_path / "sub").iterdir()) == [".coopid-outputs.json", "land.png", "land.svg"]
