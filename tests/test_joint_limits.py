"""Arm joints outside their URDF limits are reported by every run, and can end it."""

from __future__ import annotations

import numpy as np
import pytest

import coopid
from coopid.cli import main
from coopid.joint_limits import limit_report


@pytest.fixture(scope="module")
def panda():
    return coopid.load_system("panda-pair", visual=False)


def _push(system):
    return lambda t, state: np.full(system.nu, 2.0)  # 2 N m on every joint, open loop


def test_an_open_loop_run_past_the_limits_says_where(panda):
    r = coopid.simulate(panda, _push(panda), t_final=0.5)
    report = r.meta["joint_limits"]
    assert report["samples"] > 0 and r.summary()["joint_limit_samples"] == report["samples"]
    model = panda.model
    for joint, kinds in report["joints"].items():
        jid = model.getJointId(joint)
        for kind, entry in kinds.items():
            if kind == "position":
                x, lo, hi = r.q[:, model.idx_qs[jid]], model.lowerPositionLimit[model.idx_qs[jid]], \
                    model.upperPositionLimit[model.idx_qs[jid]]
            else:
                vmax = model.velocityLimit[model.idx_vs[jid]]
                x, lo, hi = r.v[:, model.idx_vs[jid]], -vmax, vmax
            bad = (x < lo) | (x > hi)
            assert entry["samples"] == bad.sum() and entry["from"] == pytest.approx(r.t[np.argmax(bad)])
            assert entry["worst"] == pytest.approx(np.maximum(lo - x, x - hi).max())


def test_stop_ends_the_run_at_the_first_sample_outside(panda):
    full = coopid.simulate(panda, _push(panda), t_final=0.5)
    stopped = coopid.simulate(panda, _push(panda), t_final=0.5, joint_limits="stop")
    first = min(k["from"] for kinds in full.meta["joint_limits"]["joints"].values() for k in kinds.values())
    assert stopped.diverged and stopped.t[-1] == pytest.approx(first)
    assert "passed its" in stopped.reason and "joint_limits='stop'" in stopped.reason
    np.testing.assert_array_equal(stopped.q, full.q[: len(stopped.t)])


def test_a_tracking_run_within_the_limits_reports_none(fixed_system):
    r = coopid.simulate(fixed_system, coopid.CooperativeController(fixed_system), t_final=0.5)
    assert r.meta["joint_limits"] == {"samples": 0, "joints": {}}
    assert limit_report(fixed_system, r.q, r.v, r.t)["samples"] == 0


def test_bad_mode_and_the_command_line(panda, tmp_path, capsys):
    with pytest.raises(coopid.UnknownName, match="'report', 'stop'"):
        coopid.simulate(panda, _push(panda), t_final=0.01, joint_limits="clamp")
    fast = ["simulate", "--system", "panda-pair", "--trajectory", "spatial-circle:radius=0.3:period=1",
            "--kp", "400", "--kd", "40", "--t-final", "1"]  # a 30 cm circle a second: too fast for a Panda
    assert main([*fast, "--out", str(tmp_path / "report")]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.strip().startswith("joint limits"))
    assert "samples outside the URDF limits: left_panda_joint1 (velocity)" in line
    assert main([*fast, "--joint-limits", "stop", "--out", str(tmp_path / "stop")]) == 1  # stopped early
    assert "passed its velocity limit" in capsys.readouterr().out
