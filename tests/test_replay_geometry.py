"""coopid.viz.replay's geometry, layout and frames: Pinocchio's shapes placed as meshcat draws them."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("meshcat")

import coopid  # noqa: E402
from coopid.viz.replay.frames import sample  # noqa: E402  (after the meshcat check)
from coopid.viz.replay.geometry import ribbon  # noqa: E402
from coopid.viz.replay.layout import trail_pieces  # noqa: E402
from coopid.viz.replay.runs import load_runs  # noqa: E402

pytest_plugins = ["replay_support"]


def test_cylinders_are_turned_from_urdf_z_to_meshcat_y(fixed_system):
    """A link cylinder (URDF: along z, turned onto x) spans its joint to the next joint."""
    import pinocchio as pin

    res = coopid.simulate(fixed_system, lambda t, s: np.zeros(6), t_final=0.004, dt=0.002,
                          control_period=None)
    run = load_runs([res], None, None)[0]
    fr = sample(run, 30)
    shapes = {name: (g, corr) for g, name, _geo, corr, *_ in fr.shapes}
    data = fixed_system.placements(fixed_system.q0)
    for link in ("arm1_link1", "arm2_link3"):
        g, corr = shapes[f"{link}_0"]
        M = fr.geom[0, g] @ corr
        ends = [(M @ [0, y, 0, 1])[:3] for y in (-0.5, 0.5)]   # meshcat cylinder: along y, length 1
        start = data.oMf[fixed_system.model.getFrameId(link)].translation
        tip = pin.SE3(data.oMf[fixed_system.model.getFrameId(link)]).act(np.array([1.0, 0, 0]))
        assert min(np.linalg.norm(ends[0] - start), np.linalg.norm(ends[1] - start)) < 1e-9
        assert min(np.linalg.norm(ends[0] - tip), np.linalg.norm(ends[1] - tip)) < 1e-9
    assert {"base_0", "object_0", "arm1_ee_0"} <= set(shapes)
    assert [name for _g, name, *_rest, is_obj in fr.shapes if is_obj] == ["object_0"]


def test_ribbon_and_trail_pieces():
    pts = np.column_stack([np.linspace(0, 1, 11), np.zeros(11)])
    v, f = ribbon(pts, 0.1, 0.2)
    assert v.shape == (22, 3) and f.shape == (20, 3)
    assert np.allclose(v[0::2, 1], 0.05) and np.allclose(v[1::2, 1], -0.05) and np.allclose(v[:, 2], 0.2)
    _, dashed = ribbon(pts, 0.1, 0.2, dash=0.2)
    assert 0 < len(dashed) < len(f)
    v, f = ribbon(np.zeros((5, 2)), 0.1, 0.0)  # a run that does not move: no crash
    assert np.all(np.isfinite(v))
    pieces = trail_pieces(1000)
    assert len(pieces) <= 150 and pieces[0][0] == 0 and pieces[-1][1] == 999
    assert all(a[1] == b[0] for a, b in zip(pieces, pieces[1:], strict=False))
