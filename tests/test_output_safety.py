"""Nothing a user owns is replaced: every writer of coopid, on the command line and in Python.

Each writer is tried over a folder of the user's, a plain file of the user's (with and
without ``--force``), and coopid's own earlier output; the user's files and folder listings
are compared byte for byte before and after, and no temporary is left. A write killed
midway (``kill -9``) leaves its temporary, which the next write to the same path removes.
"""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import coopid
from coopid.cli import main
from coopid.exceptions import OutputExists
from coopid.outputs import (
    FIGURES_MARKER,
    MANIFEST,
    atomic_directory,
    coopid_output_kind,
    remove_stale_temporaries,
    write_file,
)
from coopid.presets import PAPER
from coopid.tuning import tune_gains
from coopid.viz.plots import save_figure, write_figures

TUNE = ["--popsize", "3", "--generations", "1", "--no-progress", "--no-validation"]


@pytest.fixture(scope="module")
def run_folder(tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("source") / "run"
    assert main(["simulate", "--t-final", "0.05", "--out", str(out)]) == 0
    return out


def snapshot(folder: Path) -> dict[str, bytes | None]:
    """Every entry under ``folder``: a file's bytes, None for a folder."""
    return {p.relative_to(folder).as_posix(): (p.read_bytes() if p.is_file() else None)
            for p in sorted(folder.rglob("*"))}


def _figure(*_):
    from matplotlib.figure import Figure

    fig = Figure(figsize=(2, 2))
    fig.add_subplot().plot([0, 1], [1, 0])
    return fig


def _cli(argv_of):
    def write(dest: Path, force: bool) -> None:
        code = main(argv_of(str(dest)) + (["--force"] if force else []))
        if code == 2:
            raise OutputExists("{path}: refused", dest)
        assert code == 0
    return write


def _replay_api(dest, force, run):
    from coopid.viz.replay import replay

    replay([run], html=dest, force=force)


#: name -> (what it writes, writer(dest, force, run_folder)); folders then files.
WRITERS = {
    "coopid simulate --out": ("folder", lambda d, f, r: _cli(
        lambda o: ["simulate", "--t-final", "0.01", "--out", o])(d, f)),
    "coopid tune --out": ("folder", lambda d, f, r: _cli(lambda o: ["tune", *TUNE, "--out", o])(d, f)),
    "coopid plot --out": ("folder", lambda d, f, r: _cli(lambda o: ["plot", str(r), "--format", "png", "--dpi",
                                                                    "20", "--out", o])(d, f)),
    "coopid reproduce --out": ("folder", lambda d, f, r: _cli(lambda o: ["reproduce", "--quick", "--out", o])(d, f)),
    "SimulationResult.save": ("folder", lambda d, f, r: coopid.SimulationResult.load(r).save(d, force=f)),
    "TuningResult.save": ("folder", lambda d, f, r: tune_gains(
        coopid.load_system("paper"), popsize=3, generations=1, validate=False, progress=False).save(d, force=f)),
    "write_figures": ("folder", lambda d, f, r: write_figures(r, d, formats="png", dpi=20,
                                                                               force=f)),
    "coopid replay --html": ("file", lambda d, f, r: _cli(lambda o: ["replay", str(r), "--html", o])(d, f)),
    "replay(html=...)": ("file", lambda d, f, r: _replay_api(d, f, r)),
    "SystemSpec.to_toml": ("file", lambda d, f, r: PAPER.to_toml(d, force=f)),
    "coopid grasp --out": ("file", lambda d, f, r: _cli(lambda o: ["grasp", "--out", o])(d, f)),
    "save_figure": ("file", lambda d, f, r: save_figure(
        _figure(), d.with_suffix(""), ("png",), dpi=20, force=f)),
}
#: Writers whose own earlier output is replaced here (reproduce takes half a minute: its
#: replacement is the same atomic_directory, tested by the others).
REPLACED = [name for name in WRITERS if name != "coopid reproduce --out"]


def _dest(tmp_path: Path, name: str, what: str) -> Path:
    stem = "out" if what == "folder" else ("out.png" if name == "save_figure" else "out.toml"
                                           if name in ("SystemSpec.to_toml", "coopid grasp --out") else "out.html")
    return tmp_path / "place" / stem


@pytest.mark.parametrize("name", WRITERS)
def test_a_folder_and_a_file_of_the_users_are_never_replaced(name, run_folder, tmp_path):
    what, write = WRITERS[name]
    place = tmp_path / "place"
    place.mkdir()
    dest = _dest(tmp_path, name, what)
    # the user's folder at the output path, then the user's plain file there
    dest.mkdir()
    (dest / "chapter.tex").write_text("\\section{mine}")
    (dest / "data").mkdir()
    (dest / "data" / "table.csv").write_bytes(b"1,2,3\r\n")
    before = snapshot(tmp_path)
    for force in (False, True):
        with pytest.raises(OutputExists):
            write(dest, force, run_folder)
        assert snapshot(tmp_path) == before, f"{name} (force={force}) changed the user's folder"
    for p in sorted(dest.rglob("*"), reverse=True):
        p.rmdir() if p.is_dir() else p.unlink()
    dest.rmdir()
    dest.write_bytes(b"\\documentclass{article} my thesis")
    before = snapshot(tmp_path)
    for force in (False, True):
        with pytest.raises(OutputExists):
            write(dest, force, run_folder)
        assert snapshot(tmp_path) == before, f"{name} (force={force}) changed the user's file"


@pytest.mark.parametrize("name", REPLACED)
def test_coopids_own_earlier_output_is_replaced_only_with_force(name, run_folder, tmp_path):
    what, write = WRITERS[name]
    dest = _dest(tmp_path, name, what)
    write(dest, False, run_folder)
    kind = coopid_output_kind(dest)
    assert (kind == "file") if what == "file" else kind in ("run", "tuning", "figures", "report")
    before = snapshot(tmp_path)
    with pytest.raises(OutputExists):
        write(dest, False, run_folder)
    assert snapshot(tmp_path) == before
    write(dest, True, run_folder)
    assert coopid_output_kind(dest) == kind
    leftovers = [p.name for p in dest.parent.iterdir() if p.name not in (dest.name, MANIFEST)]
    assert leftovers == [], f"{name} left {leftovers}"


def test_a_file_coopid_wrote_and_the_user_edited_is_kept(tmp_path):
    spec = PAPER
    path = spec.to_toml(tmp_path / "system.toml")
    assert coopid_output_kind(path) == "file"
    path.write_text(path.read_text() + "# my own note\n")
    edited = path.read_bytes()
    with pytest.raises(OutputExists, match="has changed since coopid wrote it"):
        spec.to_toml(path, force=True)
    assert path.read_bytes() == edited
    # a file writer never replaces a folder, even coopid's, nor a folder writer a file
    folder = tmp_path / "figs"
    atomic_directory(folder, lambda tmp: (tmp / FIGURES_MARKER).write_text(json.dumps({"format": "coopid.figures"})))
    with pytest.raises(OutputExists, match="is a folder"):
        write_file(folder, lambda fh: fh.write(b"x"), force=True)
    page = write_file(tmp_path / "page.html", lambda fh: fh.write(b"<html></html>"))
    with pytest.raises(OutputExists, match="is a file"):
        atomic_directory(page, lambda tmp: None, force=True)


def test_a_manifest_that_is_not_coopids_is_left_alone(tmp_path):
    (tmp_path / MANIFEST).write_text("the user's own notes")
    write_file(tmp_path / "a.html", lambda fh: fh.write(b"a"))
    assert (tmp_path / MANIFEST).read_text() == "the user's own notes"
    assert coopid_output_kind(tmp_path / "a.html") is None  # not listed: never replaced


def test_the_messages_speak_the_callers_words(tmp_path, capsys):
    out = tmp_path / "run"
    assert main(["simulate", "--t-final", "0.01", "--out", str(out)]) == 0
    assert main(["simulate", "--t-final", "0.01", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "pass --force to replace it" in err and "force=True" not in err
    with pytest.raises(OutputExists) as info:
        coopid.SimulationResult.load(out).save(out)
    assert "pass force=True to replace it" in str(info.value) and "--force" not in str(info.value)
    plain = tmp_path / "notes.txt"
    plain.write_text("mine")
    assert main(["replay", str(out), "--html", str(plain), "--force"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is a file coopid did not write" in err and "even with --force" in err


def _dead_pid() -> int:
    child = subprocess.Popen([sys.executable, "-c", "pass"])
    child.wait()
    return child.pid


def test_only_coopids_stale_temporaries_are_removed(tmp_path):
    from coopid.outputs.temporaries import _host

    dest = tmp_path / "R"
    dead, host = _dead_pid(), _host()
    stale = tmp_path / f".R.coopid-{dead}-{host}-abcd1234.tmp"
    stale.mkdir()
    (stale / "result.npz").write_bytes(b"half")
    stale_old = tmp_path / f".R.coopid-{dead}-{host}-efgh5678.old"
    stale_old.mkdir()
    stale_file = tmp_path / f".R.coopid-{dead}-{host}-ijkl9012.tmp"
    stale_file.write_bytes(b"half a file")
    kept = [tmp_path / f".R.coopid-{os.getpid()}-{host}-abcd1234.tmp",  # a write in progress
            tmp_path / f".R.coopid-{dead}-otherhost-abcd1234.tmp",  # another machine's
            tmp_path / ".R.mine.tmp", tmp_path / f".S.coopid-{dead}-{host}-abcd1234.tmp"]  # the user's, another's
    for k in kept:
        k.mkdir()
    assert sorted(remove_stale_temporaries(dest)) == sorted([stale, stale_old, stale_file])
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(k.name for k in kept)


def test_a_killed_run_leaves_a_temporary_the_next_run_removes(tmp_path):
    out = tmp_path / "R"
    proc = subprocess.Popen([sys.executable, "-m", "coopid", "reproduce", "--quick", "--out", str(out)],
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        temps: list[Path] = []
        while not temps and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.2)
            temps = [p for p in tmp_path.iterdir() if p.name.startswith(".R.coopid-")]
        assert temps, "reproduce wrote no temporary folder"
        time.sleep(1.0)  # let it write into it
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    assert not out.exists() and all(p.exists() for p in temps)
    assert main(["simulate", "--t-final", "0.01", "--out", str(out)]) == 0
    assert [p.name for p in tmp_path.iterdir()] == ["R"] and coopid_output_kind(out) == "run"
