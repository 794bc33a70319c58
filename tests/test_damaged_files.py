"""Damaged files: a truncated or foreign .npz, a run.json with missing or wrong keys, a
tuning folder without its history. Loaders raise one-line ResultFormatErrors naming the
file; the command line prints that line and exits 2."""

from __future__ import annotations

import json
import shutil

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.tuning.tune import TuningResult


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    system = coopid.load_system("paper")
    out = tmp_path_factory.mktemp("runs") / "run"
    coopid.simulate(system, coopid.CooperativeController(system), t_final=0.02, dt=0.005).save(out)
    return out


@pytest.fixture()
def run(saved_run, tmp_path):
    copy = tmp_path / "run"
    shutil.copytree(saved_run, copy)
    return copy


def one_line_error(path, *needles):
    with pytest.raises(coopid.ResultFormatError) as info:
        coopid.SimulationResult.load(path)
    text = str(info.value)
    assert "\n" not in text
    for needle in needles:
        assert needle in text, (needle, text)
    return text


def test_truncated_npz(run):
    data = (run / "result.npz").read_bytes()
    (run / "result.npz").write_bytes(data[: len(data) // 2])
    one_line_error(run, str(run / "result.npz"), "corrupt or truncated")
    (run / "result.npz").write_bytes(data[:200])  # only the start of the first member
    one_line_error(run, str(run / "result.npz"))


def test_foreign_npz(run):
    np.savez(run / "result.npz", weights=np.zeros(3))
    one_line_error(run, str(run / "result.npz"), "not a coopid result", "'t'")
    np.save(run / "plain.npy", np.zeros(3))
    shutil.move(run / "plain.npy", run / "result.npz")
    one_line_error(run, str(run / "result.npz"))


def test_npz_that_does_not_match_its_run_json(run):
    with np.load(run / "result.npz") as d:
        arrays = dict(d)
    arrays["q"] = arrays["q"][:, :4]
    np.savez(run / "result.npz", **arrays)
    one_line_error(run, "'q'", "10 columns")


@pytest.mark.parametrize("edit, needle", [
    (lambda m: m.pop("system"), "key 'system' is missing"),
    (lambda m: m.__setitem__("system", 3), "'system' must be"),
    (lambda m: m["system"].pop("inputs"), "'system.inputs' is missing"),
    (lambda m: m["system"].__setitem__("base", "wobbly"), "'system.base' must be one of fixed, floating, flying"),
    (lambda m: m["system"].__setitem__("input_limit", [1.0]), "'system.input_limit' must be one number per input"),
    (lambda m: m["system"].__setitem__("input_groups", {"arm1": [0, 99]}), "'system.input_groups'"),
    (lambda m: m.__setitem__("config", [1, 2]), "'config' must be a table"),
    (lambda m: m.pop("format"), "is not a coopid simulation record"),
])
def test_run_json_with_missing_or_wrong_keys(run, capsys, tmp_path, edit, needle):
    meta = json.loads((run / "run.json").read_text())
    edit(meta)
    (run / "run.json").write_text(json.dumps(meta))
    one_line_error(run, str(run / "run.json"), needle)
    # a command that reads the run says the same, in one line, with exit status 2
    capsys.readouterr()
    assert main(["plot", str(run), "--out", str(tmp_path / "figs")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err and not (tmp_path / "figs").exists()


def test_a_tuning_folder_without_its_history(tmp_path, capsys):
    out = tmp_path / "tune"
    assert main(["tune", "--popsize", "3", "--generations", "1", "--no-validation", "--no-progress",
                 "--out", str(out)]) == 0
    (out / "history.npz").unlink()
    with pytest.raises(coopid.ResultFormatError, match="without its history: history.npz is missing"):
        TuningResult.load(out)
    capsys.readouterr()
    assert main(["tune", "--popsize", "3", "--generations", "2", "--no-validation", "--no-progress",
                 "--out", str(out), "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "history.npz is missing" in err and "Traceback" not in err


def test_damaged_tuning_files(tmp_path):
    out = tmp_path / "tune"
    assert main(["tune", "--popsize", "3", "--generations", "1", "--no-validation", "--no-progress",
                 "--out", str(out)]) == 0
    good = (out / "history.npz").read_bytes()
    (out / "history.npz").write_bytes(good[:100])
    with pytest.raises(coopid.ResultFormatError, match="history.npz is corrupt or truncated"):
        TuningResult.load(out)
    np.savez(out / "history.npz", evaluated_x=np.zeros((3, 2)))
    with pytest.raises(coopid.ResultFormatError, match="lacks the arrays 'evaluated_f'"):
        TuningResult.load(out)
    (out / "history.npz").write_bytes(good)
    meta = json.loads((out / "tuning.json").read_text())
    for key in ("genes", "best_fitness"):
        broken = {k: v for k, v in meta.items() if k != key}
        (out / "tuning.json").write_text(json.dumps(broken))
        with pytest.raises(coopid.ResultFormatError, match=f"key '{key}' is missing"):
            TuningResult.load(out)
    (out / "tuning.json").write_text(json.dumps({**meta, "genes": ["kp"]}))
    with pytest.raises(coopid.ResultFormatError, match="inconsistent array shapes"):
        TuningResult.load(out)
    (out / "tuning.json").unlink()
    with pytest.raises(coopid.ResultFormatError, match="tuning.json is missing"):
        TuningResult.load(out)
    with pytest.raises(coopid.ResultFormatError, match="no such folder"):
        TuningResult.load(tmp_path / "none")
