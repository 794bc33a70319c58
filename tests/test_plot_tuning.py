"""``coopid plot`` of a tuning folder: the fitness and gain histories, and the validation run's figures."""

from __future__ import annotations

import contextlib
import io
import json
import shutil

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from coopid.cli import main  # noqa: E402
from coopid.outputs import coopid_output_kind  # noqa: E402
from coopid.tuning.tune import tune_gains  # noqa: E402
from coopid.viz.plots.files import FIGURES  # noqa: E402


def coopid(*argv: str) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(list(argv))
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def tunings(fixed_system, tmp_path_factory):
    """A small tuning of the paper's system with a short validation run, and one without."""
    folder = tmp_path_factory.mktemp("tunings")
    kw = dict(popsize=4, generations=3, seed=1)
    with_val = tune_gains(fixed_system, validation_t_final=0.2, validation_dt=0.005, **kw)
    without = tune_gains(fixed_system, validate=False, **kw)
    return with_val.save(folder / "with-validation"), without.save(folder / "no-validation")


def test_plot_of_a_tuning_draws_its_histories_and_validation_run(tunings, tmp_path):
    tuning, _ = tunings
    out = tmp_path / "figs"
    code, stdout, err = coopid("plot", str(tuning), "--out", str(out), "--format", "png", "--dpi", "40")
    assert code == 0, err
    assert "2 tuning figures" in stdout and "validation run: 6 figures" in stdout
    run_figures = [n for n in FIGURES if n != "base_motion"]  # a fixed base does not move
    expected = ["fitness_history.png", "gain_history.png"] + [f"validation-{n}.png" for n in run_figures]
    assert sorted(p.name for p in out.iterdir()) == sorted(expected + ["figures.json"])
    marker = json.loads((out / "figures.json").read_text())
    assert marker["format"] == "coopid.figures" and sorted(marker["files"]) == sorted(expected)
    assert coopid_output_kind(out) == "figures"
    img = plt.imread(out / "fitness_history.png")
    assert img.shape[0] > 100 and np.ptp(img[..., :3]) > 0.5  # drawn, not blank
    # a figure set is replaced with --force, the tuning itself is never a place for figures
    code, _, err = coopid("plot", str(tuning), "--out", str(out), "--format", "svg", "--force")
    assert code == 0, err
    assert (out / "gain_history.svg").is_file() and not (out / "gain_history.png").exists()
    code, _, err = coopid("plot", str(tuning), "--out", str(tuning), "--force")
    assert code == 2 and "would be replaced" in err
    assert plt.get_fignums() == []  # nothing left registered with pyplot


def test_plot_of_a_tuning_without_validation_and_of_a_damaged_one(tunings, tmp_path):
    _, tuning = tunings
    code, stdout, err = coopid("plot", str(tuning), "--out", str(tmp_path / "f"), "--format", "png", "--dpi", "40")
    assert code == 0, err
    assert "no validation run" in stdout
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == ["figures.json", "fitness_history.png",
                                                                  "gain_history.png"]
    damaged = tmp_path / "damaged"
    shutil.copytree(tuning, damaged)
    (damaged / "history.npz").unlink()
    code, _, err = coopid("plot", str(damaged), "--out", str(tmp_path / "g"))
    assert code == 2 and "history.npz is missing" in err and "Traceback" not in err
    assert not (tmp_path / "g").exists()
