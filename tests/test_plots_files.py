"""coopid.viz.plots files: every figure of a run, written atomically in the chosen formats."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import plot_runs  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid.viz import plots  # noqa: E402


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


def test_missing_or_corrupt_result_folder(tmp_path):
    with pytest.raises(coopid.ResultFormatError, match="no such folder"):
        plots.object_pose(tmp_path / "nope")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "result.npz").write_bytes(b"not a zip")
    (tmp_path / "bad" / "run.json").write_text("{")
    with pytest.raises(coopid.ResultFormatError, match="corrupt"):
        plots.write_figures(tmp_path / "bad", tmp_path / "out")


def test_write_figures_writes_every_figure_atomically(floating_run, fixed_run, tmp_path):
    n_figs = len(plt.get_fignums())
    paths = plots.write_figures(floating_run, tmp_path / "figs", formats=("png", "svg"), prefix="hand-",
                                dpi=40)
    assert len(plt.get_fignums()) == n_figs  # not registered with pyplot
    assert [p.name for p in paths[::2]] == [f"hand-{n}.png" for n in plots.FIGURES]
    assert all(p.stat().st_size > 1000 for p in paths)
    assert sorted(p.name for p in (tmp_path / "figs").iterdir()) == sorted([p.name for p in paths] + ["figures.json"])
    assert (tmp_path / "figs" / "hand-xy_path.svg").read_text().lstrip().startswith("<?xml")
    assert coopid.outputs.coopid_output_kind(tmp_path / "figs") == "figures"  # a figure set, as coopid plot writes
    with pytest.raises(coopid.OutputExists, match="exists"):
        plots.write_figures(floating_run, tmp_path / "figs", formats="png")
    assert len(plots.write_figures(floating_run, tmp_path / "figs", formats="png", dpi=20, force=True)) == 7
    paths = plots.write_figures(fixed_run, tmp_path / "fixed", formats=".PNG", dpi=30)
    assert len(paths) == len(plots.FIGURES) - 1 and not any("base_motion" in p.name for p in paths)
    with pytest.raises(coopid.UnknownName, match="'png'"):
        plots.write_figures(fixed_run, tmp_path / "x", formats=("gif",))
    with pytest.raises(coopid.InvalidArgument, match="prefix"):
        plots.write_figures(fixed_run, tmp_path / "x", prefix="a/b")


def test_the_style_keeps_the_interactive_mode_a_backend_set_inside_it():
    """In a fresh Jupyter kernel the first figure chooses pyplot's backend inside coopid's style,
    and the inline backend turns the interactive mode on; leaving the style must keep it on
    (restoring the mode of before hid every later figure of the notebook)."""
    import matplotlib

    from coopid.viz.plots.style import style

    before = matplotlib.is_interactive()
    try:
        matplotlib.interactive(False)
        with style():
            matplotlib.interactive(True)  # what the backend chosen inside does
        assert matplotlib.is_interactive()
        with style():
            pass
        assert matplotlib.is_interactive()  # and a style entered in that mode leaves it
    finally:
        matplotlib.interactive(before)
