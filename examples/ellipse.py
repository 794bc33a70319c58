"""A trajectory of one's own: the object's centre on an ellipse, its angle swinging.

``Ellipse`` is a frozen dataclass subclassing :class:`coopid.Trajectory` (which gives it
``describe()`` for the run's record and ``sample_many``); all it must define is
``sample(t) -> coopid.TrajectoryPoint`` with the desired planar pose (x, y, gamma), velocity
and acceleration, here in closed form. The ellipse starts at its ``start`` pose (the object's
initial pose, so the controller starts on the path) and goes round once per ``period``.

Run it (prints the tracking error; ``tests/test_examples.py`` checks it)::

    python examples/ellipse.py

or from the command line, with any controller coopid has::

    coopid simulate --trajectory examples/ellipse.py:Ellipse:a=0.15:b=0.05 --out runs/ellipse
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import coopid


@dataclass(frozen=True)
class Ellipse(coopid.Trajectory):
    """An ellipse of semi-axes ``a`` (along x) and ``b`` (along y) [m] through ``start``.

    Attributes:
        start: The pose (x, y, gamma) at t = 0 [m, rad]; the ellipse's centre is ``a`` to its -x.
        a, b: Semi-axes [m].
        period: Time of one turn [s].
        swing: Amplitude of the object angle's oscillation about its start [rad].
    """

    start: tuple[float, float, float] = (0.0, -math.sqrt(3.0), 0.0)  # the paper's initial pose
    a: float = 0.1
    b: float = 0.05
    period: float = 4.0
    swing: float = 0.05

    def __post_init__(self) -> None:
        object.__setattr__(self, "start", tuple(float(x) for x in self.start))  # plain floats for run.json

    def sample(self, t: float) -> coopid.TrajectoryPoint:
        """Desired pose, velocity and acceleration at ``t`` [s]."""
        w = 2 * math.pi / self.period
        c, s = math.cos(w * t), math.sin(w * t)
        x0, y0, g0 = self.start
        pose = np.array([x0 - self.a + self.a * c, y0 + self.b * s, g0 + self.swing * s])
        vel = np.array([-self.a * w * s, self.b * w * c, self.swing * w * c])
        acc = np.array([-self.a * w * w * c, -self.b * w * w * s, -self.swing * w * w * s])
        return coopid.TrajectoryPoint(pose, vel, acc)


def main() -> None:
    """Follow the ellipse with the computed-torque controller on both bases; print the error."""
    for base in ("fixed", "floating"):
        system = coopid.load_system("paper", base=base)
        path = Ellipse(start=tuple(system.object_pose(system.q0)))
        result = coopid.simulate(system, coopid.CooperativeController(system, path, kp=16, kd=10), t_final=4.0)
        err = np.abs(result.object_error)
        print(f"{base:8s} base: ellipse tracked with max |error| {err[:, :2].max() * 1e3:.3f} mm, "
              f"{err[:, 2].max() * 1e3:.3f} mrad ({result.meta['engine']} loop, {result.meta['wall_time']:.2f} s)")


if __name__ == "__main__":
    main()
