"""A plant's pushes in the replay (coopid.viz.replay.pushes): an arrow into the pushed frame
while a push acts, drawn by headless Chromium; none without a push."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("meshcat")

from replay_support import chromium, needs_chromium  # noqa: E402

import coopid  # noqa: E402
from coopid.viz import replay as rp  # noqa: E402
from coopid.viz.replay.pushes import PUSH_COLOR, push_arrows  # noqa: E402
from coopid.viz.replay.runs import load_runs  # noqa: E402


def _run(system, tmp_path, name, **plant):
    ctrl = coopid.CooperativeController(system, kp=16.0, kd=10.0)
    result = coopid.simulate(system, ctrl, t_final=1.0, plant=coopid.Plant(system, **plant) if plant else None)
    result.save(tmp_path / name)
    return tmp_path / name


def test_push_arrows_come_from_the_plants_record(floating_system, tmp_path):
    run = _run(floating_system, tmp_path, "pushed", push=[((3.0, 4.0, 0.5), 0.2, 0.1)],
               base_push=((0.0, 0.0, 2.0), 0.3, 0.1))
    arrows = push_arrows(load_runs([run])[0])
    assert len(arrows) == 1  # the base push is a pure moment: no arrow (the labels name it)
    (on, direction, start, end), = arrows
    assert on == "object" and (start, end) == (0.2, pytest.approx(0.3))
    np.testing.assert_allclose(direction, [0.6, 0.8, 0.0])


@needs_chromium
def test_a_push_is_drawn_while_it_acts(fixed_system, tmp_path):
    """A push over the whole run draws an orange arrow at the object; the same run without a
    push has none of its colour there."""
    pushed = _run(fixed_system, tmp_path, "pushed", push=((3.0, 0.0, 0.0), 0.0, 5.0))  # past the end
    plain = _run(fixed_system, tmp_path, "plain")
    colour = np.array([(PUSH_COLOR >> 16) & 255, (PUSH_COLOR >> 8) & 255, PUSH_COLOR & 255]) / 255

    def orange(run):
        page = rp.replay([run], html=tmp_path / f"{run.name}.html").html
        img = chromium(page.as_uri(), tmp_path / f"{run.name}.png", at=0.6)
        return int((np.abs(img - colour).max(axis=2) < 0.06).sum())

    with_push, without = orange(pushed), orange(plain)
    assert with_push > without + 200, (with_push, without)
