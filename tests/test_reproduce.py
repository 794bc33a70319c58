"""coopid reproduce: the report's numbers are the saved results' numbers."""

from __future__ import annotations

import json

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.reproduce import report_numbers
from coopid.tuning.fitness import gain_fitness
from coopid.tuning.tune import TuningResult


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    out = tmp_path_factory.mktemp("repro") / "results"
    assert main(["reproduce", "--out", str(out), "--quick", "--format", "png", "svg"]) == 0
    return out


def test_everything_is_written(folder):
    for name in ("report.md", "report.json", "replay.html"):
        assert (folder / name).is_file()
    for run in ("hand-fixed", "hand-floating", "tuned-fixed", "tuned-floating", "paper-gains-fixed"):
        assert (folder / "runs" / run / "result.npz").is_file()
        assert (folder / "figures" / run / "object_pose.png").stat().st_size > 10_000
        assert (folder / "figures" / run / "object_pose.svg").read_text().startswith("<?xml")  # --format png svg
    assert (folder / "figures" / "hand-floating" / "base_motion.png").is_file()
    assert (folder / "figures" / "tuning-fixed" / "fitness_history.png").is_file()
    assert not list(folder.parent.glob(".results.*"))  # no temporary folder left


def test_report_numbers_are_the_saved_ones(folder):
    report = json.loads((folder / "report.json").read_text())
    text = (folder / "report.md").read_text()
    hand = coopid.SimulationResult.load(folder / "runs" / "hand-fixed")
    floating = coopid.SimulationResult.load(folder / "runs" / "hand-floating")
    # recomputed here from the arrays, not from the summary
    peak_arm1 = float(np.abs(hand.joint_torque[:, :3]).max())
    assert report["runs"]["hand-fixed"]["max_input"]["arm1"] == pytest.approx(peak_arm1, rel=1e-12)
    assert f"{peak_arm1:.3g} N m" in text
    disp = float(np.hypot(floating.base_pose[:, 0], floating.base_pose[:, 1]).max())
    assert report["runs"]["hand-floating"]["base_displacement"] == pytest.approx(disp, rel=1e-12)
    assert f"{disp:.3g} m" in text
    tuned = TuningResult.load(folder / "tuning" / "fixed")
    assert report["tuning"]["fixed"]["best_fitness"] == tuned.best_fitness
    system = coopid.load_system("paper")
    assert tuned.best_fitness == pytest.approx(gain_fitness(system, tuned.best_gains["kp"], tuned.best_gains["kd"]),
                                               rel=1e-12)
    assert f"kp {tuned.best_gains['kp']:.5g}" in text
    assert report_numbers(folder)["runs"] == report["runs"]  # the report is reproducible from the files
    assert "Where coopid differs from the paper" in text


def test_the_model_wrong_section_is_the_saved_runs(folder):
    """robustness.json's payload sweep and push, recomputed: the tuned gains on a plant with the
    bar twice as heavy give the error the report shows, the factor 1 run is the nominal one, and
    the figure is written."""
    from coopid.robustness import error_measures

    sweeps = json.loads((folder / "robustness.json").read_text())
    report = json.loads((folder / "report.json").read_text())["robustness"]
    text = (folder / "report.md").read_text()
    system = coopid.load_system("paper")
    s = sweeps["fixed"]
    kp, kd = s["gains"]["tuned"]["kp"], s["gains"]["tuned"]["kd"]
    heavy = coopid.simulate(system, coopid.CooperativeController(system, kp=kp, kd=kd), t_final=s["t_final"],
                            dt=s["dt"], plant=coopid.Plant(system, payload_mass_scale=2.0))
    again = error_measures(system, heavy, s["t_final"])["rms_last_s"]
    assert report["fixed"]["gain_sets"]["tuned"]["rms_last_s"]["2.0"] == pytest.approx(again, rel=1e-12)
    assert f"{1e3 * again:.3g} mm" in text and "## When the model is wrong" in text
    hand = coopid.SimulationResult.load(folder / "runs" / "hand-fixed")
    nominal = s["runs"]["hand-tuned"][s["factors"].index(1.0)]
    assert nominal["rms_last_s"] == pytest.approx(error_measures(system, hand, s["t_final"])["rms_last_s"], rel=1e-12)
    assert s["pushes"]["tuned"]["peak_deviation"] > 1e-3  # a 20 N push shows
    assert (folder / "figures" / "robustness" / "payload_sweep.png").stat().st_size > 10_000


def test_existing_output_is_refused(folder, capsys):
    assert main(["reproduce", "--out", str(folder), "--quick"]) == 2
    assert "exists" in capsys.readouterr().err


def test_ablation_section_recomputed_from_the_files(folder):
    report = json.loads((folder / "report.json").read_text())
    text = (folder / "report.md").read_text()
    a = report["ablation"]
    assert "## Why the paper's gains differ" in text and "**Conclusion.**" in text
    assert "figures/landscape/fitness_landscape.png" in text
    assert (folder / "figures" / "landscape" / "fitness_landscape.png").stat().st_size > 10_000
    system = coopid.load_system("paper")
    options = {"baseline": {}, "no_torque_limit": {"apply_torque_limit": False},
               "error_after_step": {"error_sample": "after"}, "equal_split": {"wrench_split": "equal"}}
    for name, opts in options.items():
        assert [e["seed"] for e in a[name]] == [0, 1, 2]
        for e in a[name]:
            t = TuningResult.load(folder / "ablation" / name / f"seed-{e['seed']}")
            saved = (t.best_gains["kp"], t.best_gains["kd"], t.best_fitness)
            assert (e["kp"], e["kd"], e["fitness"]) == saved
            assert f"| {e['kp']:.5g} | {e['kd']:.5g} | {e['fitness']:.6g} |" in text
        e = a[name][1]  # the fitness is the fitness of the switch it names
        assert e["fitness"] == pytest.approx(gain_fitness(system, e["kp"], e["kd"], **opts), rel=1e-12)
    assert set(a["no_torque_limit"][0]) >= {"seed", "kp", "kd", "fitness"}
    main_tuning = TuningResult.load(folder / "tuning" / "fixed")  # reused as the baseline's seed 0, not rerun
    reused = TuningResult.load(folder / "ablation" / "baseline" / "seed-0")
    assert reused.best_gains == main_tuning.best_gains and reused.best_fitness == main_tuning.best_fitness
    assert reused.validation is None and main_tuning.validation is not None
    np.testing.assert_array_equal(reused.history.best_f, main_tuning.history.best_f)
    land = np.load(folder / "ablation" / "landscape.npz")
    paper_kp, paper_kd = 42950.816466, 312.897062
    assert land["kp"][0] <= 16 and land["kp"][-1] >= paper_kp
    assert land["kd"][0] <= 10 and land["kd"][-1] >= paper_kd
    f = land["unlimited"]
    assert a["landscape"]["unlimited"]["min_fitness"] == float(f[np.isfinite(f)].min())
    assert report_numbers(folder)["ablation"] == json.loads(json.dumps(a))  # reproducible from the files



def test_figures_are_png_unless_asked(capsys):
    from coopid.cli import build_parser

    parser = build_parser()
    assert parser.parse_args(["reproduce", "--out", "x"]).format == ["png"]
    assert parser.parse_args(["reproduce", "--out", "x", "--format", "png", "pdf"]).format == ["png", "pdf"]
    with pytest.raises(SystemExit):
        parser.parse_args(["reproduce", "--out", "x", "--format", "bmp"])
    assert "invalid choice: 'bmp'" in capsys.readouterr().err


def test_formats_are_checked_before_any_work(tmp_path, capsys):
    from coopid.exceptions import InvalidArgument, UnknownName
    from coopid.reproduce import ReproduceConfig

    assert ReproduceConfig(formats=("PNG", ".svg")).formats == ("png", "svg")
    assert ReproduceConfig(formats="png").formats == ("png",)  # one format, not its letters
    with pytest.raises(UnknownName):
        ReproduceConfig(formats=("png", "jpg"))
    with pytest.raises(InvalidArgument, match="formats"):
        ReproduceConfig(formats=("svg",))  # report.md shows PNG
    assert main(["reproduce", "--out", str(tmp_path / "r"), "--format", "svg"]) == 2
    err = capsys.readouterr().err
    assert "png" in err and len(err.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
