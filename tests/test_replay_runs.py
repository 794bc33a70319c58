"""coopid.viz.replay's runs: missing, corrupt and foreign result folders are refused, clearly."""

from __future__ import annotations

import json
import shutil

import pytest

pytest.importorskip("meshcat")
pytest.register_assert_rewrite("replay_support")

from replay_support import cli  # noqa: E402

from coopid.exceptions import ResultFormatError  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402  (after the meshcat check)

pytest_plugins = ["replay_support"]


def test_missing_and_corrupt_runs(runs, tmp_path):
    code, _, err = cli(str(tmp_path / "nope"), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "not a coopid result folder" in err and "Traceback" not in err
    bad = tmp_path / "bad"
    shutil.copytree(runs[0], bad)
    (bad / "run.json").write_text("{not json")
    with pytest.raises(ResultFormatError, match="corrupt"):
        rp.replay([runs[0], bad], html=tmp_path / "y.html")
    assert not (tmp_path / "y.html").exists()


def test_run_whose_system_cannot_be_loaded(runs, tmp_path):
    unknown = tmp_path / "unknown"
    shutil.copytree(runs[0], unknown)
    meta = json.loads((unknown / "run.json").read_text())
    meta["system"]["name"] = "my_own_robot"
    del meta["system"]["spec"]  # a run written before runs recorded their spec names its system only
    (unknown / "run.json").write_text(json.dumps(meta))
    code, _, err = cli(str(unknown), "--html", str(tmp_path / "x.html"))
    assert code == 2 and "'my_own_robot'" in err and "cannot be loaded" in err

    other = tmp_path / "other-version"
    shutil.copytree(runs[1], other)           # floating run (nq 14) relabelled as fixed (nq 10)
    meta = json.loads((other / "run.json").read_text())
    meta["system"]["base"] = "fixed"
    (other / "run.json").write_text(json.dumps(meta))
    with pytest.raises(rp.ReplayError, match="nq = 10"):
        rp.replay(other, html=tmp_path / "y.html")
    with pytest.raises(rp.ReplayError, match="fps"):
        rp.replay(runs, html=tmp_path / "z.html", fps=0)
    assert not any(tmp_path.glob("*.html"))
