"""scripts/robustness_study.py --quick: the study's record, its figures, and what its numbers mean.

The quick study (budgets 4 x 1, one seed, four scenarios, three payload points) on the
paper's fixed base, in this process: study.json holds every gain set's tuning, held-out
scores and sweep runs; the hand-tuned run at payload factor 1 is a plain ``coopid.simulate``
run's error to the last bit (a plant without differences is the model itself); the error grows
as the payload departs from the model; and the outputs are not overwritten without --force.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
from module_support import load_module

import coopid

TOP = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def study_script():
    return load_module("robustness_study", TOP / "scripts" / "robustness_study.py")


@pytest.fixture(scope="module")
def quick(study_script, tmp_path_factory):
    out = tmp_path_factory.mktemp("robustness") / "study"
    assert study_script.main(["--quick", "--systems", "paper-fixed", "--out", str(out)]) == 0
    return out, json.loads((out / "study.json").read_text())


def test_the_quick_study_records_every_number_and_draws_its_figures(study_script, quick):
    out, study = quick
    assert set(study) == {"systems", "meta"} and list(study["systems"]) == ["paper-fixed"]
    s = study["systems"]["paper-fixed"]
    assert list(s["gains"]) == ["hand", "nominal-s0", "robust-s0"]
    assert (s["gains"]["hand"]["kp"], s["gains"]["hand"]["kd"]) == (16.0, 10.0)
    robust = s["gains"]["robust-s0"]
    assert robust["tuning"]["scenarios"]["count"] == 4 and robust["tuning"]["aggregate"] == "worst"
    (row,) = s["held_out"]["per_seed"]
    for kind in ("hand", "nominal", "robust"):
        assert len(row[kind]["per_scenario"]) == 4
        assert row[kind]["worst"] == max(row[kind]["per_scenario"])
        assert math.isclose(row[kind]["mean"], np.mean(row[kind]["per_scenario"]), rel_tol=1e-12)
    # the robust tuning's own held-out score of its gains is the study's, on the same plants
    assert math.isclose(row["robust"]["worst"], robust["tuning"]["held_out"]["tuned"], rel_tol=1e-12)
    assert set(s["held_out"]["robust_wins"]) == {"worst", "mean"}
    for kind, xs in study_script.QUICK.items():
        sweep = s["sweeps"][kind]
        assert sweep["x"] == list(xs)
        assert all(len(v) == len(xs) and not any(r["diverged"] for r in v) for v in sweep["runs"].values())
    push = s["push"]["runs"]["hand"]
    assert push["peak_deviation"] > study_script.RECOVERED and 0 < push["recovery_time"] < 3
    assert push["peak_time"] > study_script.PUSH_START
    for name in study_script.FIGURES:
        assert (out / name).stat().st_size > 10_000, name
    assert "## Held-out plants" in (out / "summary.md").read_text()


def test_at_the_nominal_payload_the_study_runs_plain_simulate_and_errors_grow_away_from_it(quick):
    _, study = quick
    s = study["systems"]["paper-fixed"]
    system = coopid.load_system("paper", base="fixed")
    plain = coopid.simulate(system, coopid.CooperativeController(system, kp=16, kd=10), t_final=4.0, dt=1e-3)
    e = np.linalg.norm(plain.object_error[:, :2], axis=1)
    sweep = s["sweeps"]["payload_mass_scale"]
    at = dict(zip(sweep["x"], sweep["runs"]["hand"], strict=True))
    assert at[1.0]["rms"] == float(np.sqrt(np.mean(e**2))) and at[1.0]["final"] == float(e[-1])
    for metric in ("rms", "rms_last_s", "final"):
        assert at[0.5][metric] > at[1.0][metric] < at[2.0][metric], metric
    assert at[2.0]["rms_last_s"] > 10 * at[1.0]["rms_last_s"]  # what is left after the transient: the model error


def test_the_study_does_not_overwrite_without_force_nor_a_file_it_did_not_write(study_script, quick, tmp_path, capsys):
    out, _ = quick
    assert study_script.main(["--quick", "--out", str(out)]) == 2
    assert "exists" in capsys.readouterr().err
    (tmp_path / "study.json").write_text("mine")
    assert study_script.main(["--quick", "--force", "--out", str(tmp_path)]) == 2
    assert (tmp_path / "study.json").read_text() == "mine"


def test_replot_draws_an_earlier_study_again_without_running_it(study_script, quick, tmp_path):
    out, _ = quick
    again = tmp_path / "again"
    assert study_script.main(["--replot", str(out / "study.json"), "--out", str(again)]) == 0
    assert (again / "summary.md").read_text() == (out / "summary.md").read_text()
    assert all((again / name).is_file() for name in study_script.FIGURES) and not (again / "study.json").exists()
