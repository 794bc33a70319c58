"""``coopid plot`` (coopid.cli.plot)."""

from __future__ import annotations

import argparse

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import plot_runs  # noqa: E402
import pytest  # noqa: E402

import coopid  # noqa: E402
from coopid.cli import plot as plot_cli  # noqa: E402
from coopid.viz import plots  # noqa: E402


@pytest.fixture(autouse=True)
def _close_figures():
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def floating_run(tmp_path_factory):
    return plot_runs.floating(tmp_path_factory)


def _plot_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="coopid")
    plot_cli.add_parser(parser.add_subparsers(dest="command", required=True))
    return parser


def test_cmd_plot_writes_refuses_and_replaces(floating_run, tmp_path, capsys):
    run = tmp_path / "run"
    floating_run.save(run)
    out = tmp_path / "figs"
    args = _plot_parser().parse_args(["plot", str(run), "--out", str(out), "--format", "png", "--dpi", "40"])
    assert args.func is plot_cli.run and args.func(args) == 0
    assert "free-floating base" in capsys.readouterr().out
    # the figures, and the marker that makes the folder a coopid figure set for a later --force
    assert sorted(p.name for p in out.iterdir()) == sorted([f"{n}.png" for n in plots.FIGURES] + ["figures.json"])
    (out / "mine.txt").write_text("keep")
    with pytest.raises(coopid.OutputExists, match="force=True") as info:
        args.func(args)
    assert "pass --force" in info.value.cli_message()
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


def test_coopid_main_runs_plot(floating_run, tmp_path, capsys):
    from coopid import cli

    sub = next(a for a in cli.build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert "plot" in sub.choices
    run = tmp_path / "run"
    floating_run.save(run)
    argv = ["plot", str(run), "--out", str(tmp_path / "figs"), "--format", "png", "--dpi", "30"]
    assert cli.main(argv) == 0
    assert cli.main(["plot", str(tmp_path / "nope"), "--out", str(tmp_path / "f2")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("coopid plot: error:") and "Traceback" not in err
