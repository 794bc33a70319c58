"""coopid.viz.plots run figures (object, arm and base figures) on short real runs."""

from __future__ import annotations

import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import plot_runs  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid.viz import plots  # noqa: E402

RUN_FIGURES = [plots.object_pose, plots.xy_path, plots.object_velocity, plots.joint_torques,
               plots.internal_forces, plots.base_motion, plots.base_forces]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def fixed_run(tmp_path_factory):
    return plot_runs.fixed(tmp_path_factory)


@pytest.fixture(scope="module")
def floating_run(tmp_path_factory):
    return plot_runs.floating(tmp_path_factory)


@pytest.fixture(scope="module")
def flying_run(tmp_path_factory):
    return plot_runs.flying(tmp_path_factory)


@pytest.fixture(scope="module")
def runs(fixed_run, floating_run, flying_run):
    return {"fixed": fixed_run, "floating": floating_run, "flying": flying_run}


# -- figures ------------------------------------------------------------------------------------
@pytest.mark.parametrize("base", ["fixed", "floating", "flying"])
@pytest.mark.parametrize("figure", RUN_FIGURES, ids=lambda f: f.__name__)
def test_every_figure_draws_a_saved_run_and_writes_a_file(runs, base, figure, tmp_path):
    result = runs[base]
    if figure is plots.base_motion and base == "fixed":
        with pytest.raises(coopid.InvalidArgument, match="fixed base"):
            figure(result)
        return
    fig = figure(result)
    assert fig.axes and all(a.get_xlabel() or a.get_ylabel() for a in fig.axes)
    base_words = {"fixed": "fixed base", "floating": "free-floating base", "flying": "free-flying base"}
    title = fig._suptitle.get_text() if fig._suptitle else fig.axes[0].get_title()
    assert base_words[base] in title and "kp" in title and "kd" in title
    out = tmp_path / f"{figure.__name__}.png"
    fig.savefig(out, dpi=40)
    assert out.stat().st_size > 1000


def test_figures_take_a_result_folder_path(fixed_run, tmp_path):
    fixed_run.save(tmp_path / "run")
    fig = plots.xy_path(tmp_path / "run")
    assert fig.axes[0].get_aspect() == 1.0


@pytest.mark.parametrize("figure, shape", [
    (plots.object_pose, (3, 2)), (plots.object_velocity, (3, 1)), (plots.joint_torques, (2, 1)),
    (plots.internal_forces, (3, 1)), (plots.base_motion, (2, 1)), (plots.base_forces, (2, 1)),
])
def test_figures_draw_into_given_axes(floating_run, figure, shape):
    fig, axes = plt.subplots(*shape)
    n_figs = len(plt.get_fignums())
    assert figure(floating_run, axes=axes, title="") is fig
    assert len(plt.get_fignums()) == n_figs and all(a.lines for a in np.ravel(axes))
    assert fig._suptitle is None  # title="" leaves the caller's figure alone
    with pytest.raises(coopid.InvalidArgument, match="axes"):
        figure(floating_run, axes=np.ravel(axes)[:-1])


def test_single_axes_figures_draw_into_given_ax(floating_run):
    fig, ax = plt.subplots()
    assert plots.xy_path(floating_run, ax=ax) is fig and ax.lines
    fig2, ax2 = plt.subplots()
    assert plots.fitness_history([3.0, 2.0, 1.0], [4.0, 3.0, 2.0], ax=ax2) is fig2
    assert ax2.get_yscale() == "log" and len(ax2.lines) == 2


def test_object_pose_dashed_desired_solid_actual(floating_run):
    fig = plots.object_pose(floating_run)
    ax = fig.axes[0]
    styles = {line.get_label(): line.get_linestyle() for line in ax.lines}
    assert styles["desired"] == "--" and styles["actual"] == "-"
    np.testing.assert_allclose(ax.lines[0].get_ydata(), floating_run.object_pose[:, 0])


def test_object_velocity_differences_match_the_trajectory(floating_run):
    traj = coopid.CircleTrajectory()
    by_gradient = plots.object_velocity(floating_run)
    exact = plots.object_velocity(floating_run, trajectory=traj)
    for a, b in zip(by_gradient.axes, exact.axes, strict=True):
        da = [ln for ln in a.lines if ln.get_label() == "desired"][0].get_ydata()
        db = [ln for ln in b.lines if ln.get_label() == "desired"][0].get_ydata()
        np.testing.assert_allclose(da, db, atol=1e-5)  # second-order differences, dt = 1 ms
    with pytest.raises(coopid.InvalidArgument, match="trajectory"):
        plots.object_velocity(floating_run, trajectory=object())


def test_joint_torques_draw_limits_and_the_commanded_input_when_saturated(fixed_run, flying_run):
    assert fixed_run.saturated().any()
    fig = plots.joint_torques(fixed_run)
    ax = fig.axes[0]
    limits = [ln for ln in ax.lines if ln.get_linestyle() == "--"]
    assert sorted(ln.get_ydata()[0] for ln in limits) == [-50.0, 50.0]
    faint = [ln for ln in ax.lines if (ln.get_alpha() or 1.0) < 1.0 and len(ln.get_xdata())]
    assert faint and max(np.abs(ln.get_ydata()).max() for ln in faint) > 50.0
    assert ax.get_ylim()[1] < 80.0  # commanded thousands of N m do not squash the applied torques
    fig = plots.joint_torques(fixed_run, commanded=False)
    assert not [ln for ln in fig.axes[0].lines if (ln.get_alpha() or 1.0) < 1.0 and len(ln.get_xdata())]
    fig = plots.joint_torques(flying_run)
    assert len(fig.axes) == 3 and "base wrench" in fig.axes[2].get_title()


def test_internal_forces_cancel_and_share_one_range(fixed_run, floating_run):
    fig = plots.internal_forces(fixed_run)
    assert len(fig.axes) == 3 and len({a.get_ylim() for a in fig.axes}) == 1
    sums = fig.axes[2].lines
    assert max(np.abs(ln.get_ydata()).max() for ln in sums) < 1e-9
    assert np.abs(fixed_run.internal_wrench).max() > 1.0  # saturation leaves a real internal wrench
    lo, hi = plots.internal_forces(floating_run).axes[0].get_ylim()
    assert hi - lo > 1e-3  # a numerically zero internal wrench is drawn flat, not as 1e-14 noise


def test_base_motion_in_readable_units(flying_run, floating_run):
    label = plots.base_motion(flying_run).axes[0].get_ylabel()
    assert "µm" in label or "nm" in label or "mm" in label
    assert plots.base_motion(floating_run).axes[1].get_ylabel() in ("rotation [rad]", "rotation [mrad]")


def test_a_non_result_names_the_argument():
    with pytest.raises(coopid.InvalidArgument, match="result"):
        plots.object_pose(np.zeros(3))


def test_no_show_and_no_matplotlib_at_import(monkeypatch, floating_run):
    monkeypatch.setattr(plt, "show", lambda *a, **k: pytest.fail("plt.show was called"))
    plots.object_pose(floating_run)
    code = "import sys, coopid, coopid.viz.plots; sys.exit('matplotlib' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_missing_matplotlib_gives_an_install_hint(monkeypatch, floating_run):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(plots.MissingDependency, match="pip install matplotlib"):
        plots.xy_path(floating_run)
    assert plots.MissingDependency is coopid.MissingDependency
