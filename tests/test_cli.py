"""The coopid command line as a whole (coopid.cli): one entry point, every subcommand, and
errors a user can make reported on one line with exit status 2."""

from __future__ import annotations

import runpy
import sys

import pytest

import coopid
from coopid.cli import SUBCOMMANDS, build_parser, main


def test_coopid_errors_are_one_line(tmp_path, capsys):
    rc = main(["simulate", "--system", "nope", "--out", str(tmp_path / "x")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.startswith("coopid simulate: error: unknown system preset 'nope'") and "Traceback" not in err
    rc = main(["simulate", "--dt", "0.01", "--control-period", "0.015", "--t-final", "0.1",
               "--out", str(tmp_path / "y")])
    assert rc == 2 and "control_period" in capsys.readouterr().err


def test_python_m_coopid_lists_every_subcommand(monkeypatch, capsys):
    """`python -m coopid --help` is the same command line and names every subcommand."""
    monkeypatch.setattr(sys, "argv", ["coopid", "--help"])
    with pytest.raises(SystemExit) as info:
        runpy.run_module("coopid", run_name="__main__")
    assert info.value.code == 0
    text = capsys.readouterr().out
    names = [m.__name__.rsplit(".", 1)[1].replace("_", "-") for m in SUBCOMMANDS]
    assert names == ["simulate", "tune", "plot", "replay", "reproduce", "grasp", "build-kernel"]
    for name in names:
        assert f"    {name}" in text
    assert set(build_parser()._subparsers._group_actions[0].choices) == set(names)
    with pytest.raises(SystemExit):
        main(["--version"])
    assert capsys.readouterr().out.strip() == f"coopid {coopid.__version__}"


def test_a_subcommand_is_required(capsys):
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2 and "COMMAND" in capsys.readouterr().err
