"""Figures of spatial runs: the planar names, 6-D content, and ``coopid plot`` on a spatial run."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid.cli import main  # noqa: E402
from coopid.viz import plots  # noqa: E402
from coopid.viz.plots.spatial_figures import rpy  # noqa: E402


@pytest.fixture(scope="module")
def spatial_run(tmp_path_factory):
    """The Panda pair, free-floating, no meshes: 0.3 s of its default task at dt 5 ms."""
    system = coopid.load_system("panda-pair", base="floating", visual=False)
    result = coopid.simulate(system, coopid.CooperativeController(system, kp=25, kd=10), t_final=0.3, dt=0.005)
    return result.save(tmp_path_factory.mktemp("spatial-plots") / "pair")


def test_spatial_figures_are_written_with_the_planar_names(spatial_run, tmp_path):
    import matplotlib.image

    paths = plots.write_figures(spatial_run, tmp_path / "figs", formats="png", dpi=80)
    assert [p.stem for p in paths] == list(plots.FIGURES)  # a free base: base motion too
    for p in paths:
        img = matplotlib.image.imread(str(p))
        h, w = img.shape[:2]
        assert 300 < h < 900 and 500 < w < 1100, (p.name, img.shape)
        assert len(np.unique(np.round(img[..., :3] * 255).reshape(-1, 3), axis=0)) > 50, p.name


def test_spatial_panels_hold_the_six_components(spatial_run):
    r = coopid.SimulationResult.load(spatial_run)
    fig = plots.object_pose(r)
    ax = fig.axes
    assert len(ax) == 4 and "roll, pitch, yaw" in ax[2].get_title()
    # (a) x, y, z actual and desired: the first line is x, its data the object's x [m]
    assert np.allclose(ax[0].lines[0].get_ydata(), r.object_pose[:, 0])
    # the orientation error panel holds log3(R_d R^T), in mrad here (its peak is a few mrad)
    scale = 1e-3 if "mrad" in ax[3].get_ylabel() else 1.0
    assert np.allclose(np.asarray(ax[3].lines[2].get_ydata()) * scale, r.object_error[:, 5])
    assert len(plots.internal_forces(r).axes) == 2 * 3  # 2 end-effectors + their sum, force and moment
    assert len(plots.base_forces(r).axes) == 2 * 2
    left = plots.joint_torques(r).axes[0]  # the left arm's panel: its 7 joints, and their limits
    assert [ln.get_label() for ln in left.lines if "joint" in ln.get_label()] == \
        [f"panda joint{i}" for i in range(1, 8)]


def test_rpy_of_a_turn_about_z_is_the_yaw_unwrapped():
    angles = np.linspace(0, 4.0, 50)  # past pi: unwrapped
    poses = np.column_stack([np.zeros((50, 3)), np.zeros(50), np.zeros(50), np.sin(angles / 2), np.cos(angles / 2)])
    out = rpy(poses)
    assert np.allclose(out[:, 2], angles) and np.allclose(out[:, :2], 0.0)


def test_plot_and_replay_commands_on_a_spatial_run(spatial_run, tmp_path, capsys):
    assert main(["plot", str(spatial_run), "--out", str(tmp_path / "figs"), "--format", "png", "--dpi", "60"]) == 0
    assert "7 figures" in capsys.readouterr().out
    pytest.importorskip("meshcat")
    # a run recorded without meshes replays with them: its system is rebuilt from run.json
    assert main(["replay", str(spatial_run), "--html", str(tmp_path / "r.html")]) == 0
    assert "wrote" in capsys.readouterr().out and (tmp_path / "r.html").stat().st_size > 4e6
