"""coopid.plots: every figure on short real runs, drawing into given axes, files, the CLI."""

from __future__ import annotations

import argparse
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid import plots  # noqa: E402

RUN_FIGURES = [plots.object_pose, plots.xy_path, plots.object_velocity, plots.joint_torques,
               plots.internal_forces, plots.base_motion, plots.base_forces]


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


def _run(tmp_path_factory, base: str, kp: float, kd: float) -> coopid.SimulationResult:
    system = coopid.load_system("paper", base=base)
    controller = coopid.CooperativeController(system, coopid.CircleTrajectory(), kp=kp, kd=kd)
    result = coopid.simulate(system, controller, t_final=0.3, dt=0.001)
    path = tmp_path_factory.mktemp("runs") / f"{base}-{kp:g}"
    result.save(path)
    return coopid.SimulationResult.load(path)


@pytest.fixture(scope="module")
def fixed_run(tmp_path_factory):
    """Fixed base with gains high enough to saturate the torques (commanded != applied)."""
    return _run(tmp_path_factory, "fixed", 2000.0, 90.0)


@pytest.fixture(scope="module")
def floating_run(tmp_path_factory):
    return _run(tmp_path_factory, "floating", 16.0, 10.0)


@pytest.fixture(scope="module")
def flying_run(tmp_path_factory):
    return _run(tmp_path_factory, "flying", 16.0, 10.0)


@pytest.fixture(scope="module")
def runs(fixed_run, floating_run, flying_run):
    return {"fixed": fixed_run, "floating": floating_run, "flying": flying_run}


def _plot_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="coopid")
    plots.add_plot_parser(parser.add_subparsers(dest="command", required=True))
    return parser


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
    (lambda: plots.object_pose(np.zeros(3)), "result"),
])
def test_bad_arguments_name_themselves(call, match):
    with pytest.raises(coopid.InvalidArgument, match=match):
        call()


def test_missing_or_corrupt_result_folder(tmp_path):
    with pytest.raises(coopid.ResultFormatError, match="no such folder"):
        plots.object_pose(tmp_path / "nope")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "result.npz").write_bytes(b"not a zip")
    (tmp_path / "bad" / "run.json").write_text("{")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        plots.write_figures(tmp_path / "bad", tmp_path / "out")


def test_no_show_and_no_matplotlib_at_import(monkeypatch, floating_run):
    monkeypatch.setattr(plt, "show", lambda *a, **k: pytest.fail("plt.show was called"))
    plots.object_pose(floating_run)
    code = "import sys, coopid, coopid.plots; sys.exit('matplotlib' in sys.modules)"
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0


def test_missing_matplotlib_gives_an_install_hint(monkeypatch, floating_run):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(plots.MissingDependency, match="pip install matplotlib"):
        plots.xy_path(floating_run)


# -- files ----------------------------------------------------------------------------------------
def test_write_figures_writes_every_figure_atomically(floating_run, fixed_run, tmp_path):
    n_figs = len(plt.get_fignums())
    paths = plots.write_figures(floating_run, tmp_path / "figs", formats=("png", "svg"), prefix="hand-",
                                dpi=40)
    assert len(plt.get_fignums()) == n_figs  # not registered with pyplot
    assert [p.name for p in paths[::2]] == [f"hand-{n}.png" for n in plots.FIGURES]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted(p.name for p in paths)
    assert (tmp_path / "figs" / "hand-xy_path.svg").read_text().lstrip().startswith("<?xml")
    paths = plots.write_figures(fixed_run, tmp_path / "fixed", formats=".PNG", dpi=30)
    assert len(paths) == len(plots.FIGURES) - 1 and not any("base_motion" in p.name for p in paths)
    with pytest.raises(coopid.UnknownName, match="'png'"):
        plots.write_figures(fixed_run, tmp_path / "x", formats=("gif",))
    with pytest.raises(coopid.InvalidArgument, match="prefix"):
        plots.write_figures(fixed_run, tmp_path / "x", prefix="a/b")


# -- command line ---------------------------------------------------------------------------------
def test_cmd_plot_writes_refuses_and_replaces(floating_run, tmp_path, capsys):
    run = tmp_path / "run"
    floating_run.save(run)
    out = tmp_path / "figs"
    args = _plot_parser().parse_args(["plot", str(run), "--out", str(out), "--format", "png", "--dpi", "40"])
    assert args.func is plots.cmd_plot and args.func(args) == 0
    assert "free-floating base" in capsys.readouterr().out
    assert sorted(p.name for p in out.iterdir()) == sorted(f"{n}.png" for n in plots.FIGURES)
    (out / "mine.txt").write_text("keep")
    with pytest.raises(coopid.OutputExists, match="--force"):
        args.func(args)
    assert (out / "mine.txt").exists()
    args = _plot_parser().parse_args(["plot", str(run), "--out", str(out), "--force", "--format", "svg",
                                      "--dpi", "40"])
    assert args.func(args) == 0
    assert not (out / "mine.txt").exists() and (out / "object_pose.svg").is_file()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]  # no temporary folders left


def test_cmd_plot_errors(floating_run, tmp_path, capsys):
    parser = _plot_parser()
    args = parser.parse_args(["plot", str(tmp_path / "missing"), "--out", str(tmp_path / "figs")])
    with pytest.raises(coopid.ResultFormatError, match="no such folder"):
        args.func(args)
    assert not (tmp_path / "figs").exists()
    run = tmp_path / "run"
    floating_run.save(run)
    for out in (run, tmp_path):  # --force would replace the run itself
        args = parser.parse_args(["plot", str(run), "--out", str(out), "--force"])
        with pytest.raises(coopid.InvalidArgument, match="--out"):
            args.func(args)
    assert (run / "result.npz").is_file()
    with pytest.raises(SystemExit) as info:
        parser.parse_args(["plot", str(run), "--out", str(tmp_path / "f"), "--format", "gif"])
    assert info.value.code == 2 and "--format" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        parser.parse_args(["plot", str(run)])  # --out is required


def test_coopid_main_runs_plot_once_wired(floating_run, tmp_path, capsys):
    from coopid import cli

    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    if "plot" not in sub.choices:
        pytest.skip("`coopid plot` is not wired into coopid.cli yet (add_plot_parser)")
    run = tmp_path / "run"
    floating_run.save(run)
    argv = ["plot", str(run), "--out", str(tmp_path / "figs"), "--format", "png", "--dpi", "30"]
    assert cli.main(argv) == 0
    assert cli.main(["plot", str(tmp_path / "nope"), "--out", str(tmp_path / "f2")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopid plot: error:") and "Traceback" not in err
