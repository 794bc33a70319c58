"""coopid.viz.plots tuning figures: best gains and fitness per generation (paper, figures 8 and 9)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid.viz import plots  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def test_gain_and_fitness_histories(tmp_path):
    gains = np.column_stack([np.geomspace(10, 4e4, 30), np.linspace(5, 300, 30)])
    fig = plots.gain_history(gains, log=True)
    assert len(fig.axes) == 2 and all(a.get_yscale() == "log" for a in fig.axes)
    assert "k_p" in fig.axes[0].get_ylabel()
    fig, ax = plt.subplots()
    assert plots.gain_history(gains, ax=ax) is fig and len(ax.lines) == 2
    fig = plots.gain_history(gains[:, 0], names=("kp",), generations=np.arange(1, 31))
    assert fig.axes[0].lines[0].get_xdata()[0] == 1
    fig = plots.fitness_history(np.linspace(9, 1, 30), np.r_[np.inf, np.linspace(20, 2, 29)])
    fig.savefig(tmp_path / "fitness.png", dpi=40)
    assert fig.axes[0].get_yscale() == "log"
    assert plots.fitness_history([1.0, 0.5]).axes[0].lines


@pytest.mark.parametrize("call, match", [
    (lambda: plots.gain_history(np.ones((5, 3))), "best_gains"),
    (lambda: plots.gain_history([]), "best_gains"),
    (lambda: plots.gain_history(np.ones((5, 2)), generations=[1, 2]), "generations"),
    (lambda: plots.fitness_history([]), "best_fitness"),
    (lambda: plots.fitness_history([1, 2, 3], [1, 2]), "mean_fitness"),
])
def test_bad_arguments_name_themselves(call, match):
    with pytest.raises(coopid.InvalidArgument, match=match):
        call()
