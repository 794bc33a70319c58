"""--force replaces only coopid's own outputs: a folder of other files, or a plain file, is
refused even with --force (and left as it was); an earlier coopid output is replaced."""

from __future__ import annotations

import json

import pytest

import coopid
from coopid.cli import main
from coopid.outputs import FIGURES_MARKER, atomic_directory, coopid_output_kind


def simulate(out, *extra):
    return main(["simulate", "--t-final", "0.01", "--out", str(out), *extra])


def test_a_folder_of_the_users_own_files_is_never_replaced(tmp_path, capsys):
    notes = tmp_path / "notes"
    notes.mkdir()
    (notes / "ideas.txt").write_text("mine")
    for extra in ((), ("--force",)):
        assert simulate(notes, *extra) == 2
    err = capsys.readouterr().err
    assert "not a coopid output" in err and "even with --force" in err
    assert [p.name for p in notes.iterdir()] == ["ideas.txt"] and (notes / "ideas.txt").read_text() == "mine"
    assert [p.name for p in tmp_path.iterdir()] == ["notes"]  # no temporary folder left


def test_a_plain_file_is_never_replaced(tmp_path, capsys):
    plain = tmp_path / "results.csv"
    plain.write_text("1,2,3")
    assert simulate(plain, "--force") == 2
    assert "is a file" in capsys.readouterr().err and plain.read_text() == "1,2,3"
    with pytest.raises(coopid.OutputExists, match="is a file"):
        atomic_directory(plain, lambda tmp: None, force=True)
    assert main(["tune", "--popsize", "3", "--generations", "1", "--no-progress", "--no-validation",
                 "--out", str(plain), "--force"]) == 2
    assert plain.read_text() == "1,2,3"


def test_an_earlier_run_is_replaced_atomically(tmp_path):
    out = tmp_path / "run"
    assert simulate(out) == 0
    assert coopid_output_kind(out) == "run"
    assert simulate(out) == 2  # not without --force
    before = coopid.SimulationResult.load(out).meta["versions"]
    assert simulate(out, "--force", "--trajectory", "hold") == 0
    r = coopid.SimulationResult.load(out)
    assert r.meta["trajectory"]["type"] == "ConstantPose" and r.meta["versions"] == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["run"]


def test_the_kinds_coopid_recognises(tmp_path):
    assert coopid_output_kind(tmp_path / "missing") is None
    empty = tmp_path / "empty"
    empty.mkdir()
    assert coopid_output_kind(empty) == "empty"
    tune = tmp_path / "tune"
    assert main(["tune", "--popsize", "3", "--generations", "1", "--no-progress", "--no-validation",
                 "--out", str(tune)]) == 0
    assert coopid_output_kind(tune) == "tuning"
    assert main(["tune", "--popsize", "3", "--generations", "1", "--no-progress", "--no-validation", "--seed", "2",
                 "--out", str(tune), "--force"]) == 0
    assert json.loads((tune / "tuning.json").read_text())["seed"] == 2
    report = tmp_path / "report"
    report.mkdir()
    (report / "report.json").write_text(json.dumps({"versions": {"coopid": "0.1.0"}, "config": {}}))
    (report / "report.md").write_text("# report")
    assert coopid_output_kind(report) == "report"
    marked = tmp_path / "marked"
    marked.mkdir()
    (marked / FIGURES_MARKER).write_text(json.dumps({"format": "coopid.figures", "format_version": 1,
                                                     "files": ["object_pose.png"]}))
    (marked / "object_pose.png").write_bytes(b"png")
    (marked / "notes.txt").write_text("kept with the set")
    assert coopid_output_kind(marked) == "figures"
    fake = tmp_path / "fake"
    fake.mkdir()
    (fake / "run.json").write_text(json.dumps({"format": "something else"}))
    assert coopid_output_kind(fake) is None
    (fake / "report.json").write_text("{not json")
    (fake / "report.md").write_text("")
    assert coopid_output_kind(fake) is None
    for folder in (empty, report, marked):
        atomic_directory(folder, lambda tmp: (tmp / "new.txt").write_text("new"), force=True)
        assert [p.name for p in folder.iterdir()] == ["new.txt"]
    with pytest.raises(coopid.OutputExists, match="not a coopid output"):
        atomic_directory(fake, lambda tmp: None, force=True)
    assert (fake / "run.json").is_file()
