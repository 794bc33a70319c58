"""Errors that coopid raises for mistakes a user can act on.

Every error derives from :class:`CoopidError`. Subclasses keep the offending values as
attributes and, where there is a finite set of valid choices, list them in the message.
This module is the only place that defines coopid's exception types.
"""

from __future__ import annotations

from collections.abc import Iterable

__all__ = [
    "ControllerError",
    "CoopidError",
    "GraspViolation",
    "IKError",
    "InvalidArgument",
    "KernelBuildError",
    "MissingDependency",
    "MissingReplayDependency",
    "ModelError",
    "RankDeficientTask",
    "OutputExists",
    "ReplayError",
    "ResultFormatError",
    "SingularConfiguration",
    "SpecError",
    "TuningWarning",
    "UnassignedJoint",
    "UnknownName",
]


class CoopidError(Exception):
    """Root of all coopid errors."""

    def cli_message(self) -> str:
        """The message in the command line's words (``--force`` for ``force=True``); the same by default."""
        return str(self)


class InvalidArgument(CoopidError, ValueError):
    """An argument has a value coopid cannot use.

    Attributes:
        name: Name of the argument.
        value: The value that was given.
    """

    def __init__(self, name: str, value: object, expected: str) -> None:
        self.name = name
        self.value = value
        super().__init__(f"`{name}` must be {expected}, got {value!r}")


class UnknownName(CoopidError, KeyError):
    """A name (preset, frame, joint, base mode...) that does not exist.

    Attributes:
        kind: What kind of name it is ("frame", "joint", "preset", ...).
        name: The name that was asked for.
        valid: The names that exist.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.valid = tuple(valid)
        super().__init__(f"unknown {kind} {name!r}; valid: {', '.join(map(repr, self.valid))}")

    def __str__(self) -> str:  # KeyError would quote the message otherwise
        return str(self.args[0])


class ModelError(CoopidError):
    """A robot or object description that coopid cannot simulate (not planar, ...)."""


class GraspViolation(CoopidError):
    """A configuration in which an end-effector is not on its grasp frame.

    Attributes:
        grasp: Name of the violated grasp ("arm1_ee -> object_grasp1").
        residual: Norm of the pose error between the two frames.
    """

    def __init__(self, grasp: str, residual: float, tolerance: float) -> None:
        self.grasp = grasp
        self.residual = residual
        super().__init__(
            f"grasp {grasp} is violated in the initial configuration: pose residual "
            f"{residual:.3e} exceeds {tolerance:.0e}; fix the initial joint angles or object pose"
        )


class ResultFormatError(CoopidError):
    """A saved result that is missing, corrupt or from an incompatible version."""


class OutputExists(CoopidError):
    """An output path that exists: not replaced without ``force``, nor ever when it is not coopid's.

    The message names the remedy in the caller's words: ``force=True`` from Python,
    ``--force`` on the command line (:meth:`cli_message`); in ``message``, ``{path}`` stands
    for the path and ``{force}`` for the option.

    Attributes:
        path: The output path.
    """

    def __init__(self, message: str, path: object = None) -> None:
        self.path = path
        self.template = message
        super().__init__(self._words("force=True"))

    def _words(self, force: str) -> str:
        return self.template.replace("{path}", str(self.path)).replace("{force}", force)

    def cli_message(self) -> str:
        """The message with ``--force`` for the option."""
        return self._words("--force")


class MissingDependency(CoopidError, ImportError):
    """An optional package that a feature needs is not installed.

    Attributes:
        package: The importable name that is missing (``"meshcat"``, ``"matplotlib"``).
        feature: What needs it ("coopid's figures", "the Dask backend").
        pip: The command that installs it.
    """

    def __init__(self, package: str, feature: str, pip: str | None = None) -> None:
        self.package = package
        self.feature = feature
        self.pip = pip or f"pip install {package}"
        super().__init__(f"{package} is required for {feature} and is not installed; install it with `{self.pip}`")


class KernelBuildError(CoopidError):
    """The compiled engine cannot be built, loaded or run (no compiler, no headers, ...).

    Attributes:
        reason: Why, with the compiler's output where there is one.
    """

    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class ReplayError(CoopidError):
    """A replay that cannot be shown: no free port, a run that cannot be loaded, ..."""


class MissingReplayDependency(MissingDependency, ReplayError):
    """meshcat is not installed: a missing dependency, and a replay that cannot be shown.

    Catching either :class:`MissingDependency` or :class:`ReplayError` catches it.
    """


class SpecError(ModelError):
    """A system description (a :class:`~coopid.spec.SystemSpec` or a system file) that is inconsistent.

    For example no grasps, an arm or joint listed twice, a joint without an initial angle, a
    grasp frame on the wrong body, an object the arms cannot move in every direction.
    """


class UnassignedJoint(ModelError):
    """A joint of an assembled robot that is neither an arm joint nor locked.

    Attributes:
        joint: Name of the joint.
        arm_joints: The joints of the arms.
        locked: The joints that are locked.
    """

    def __init__(self, joint: str, arm_joints: Iterable[str], locked: Iterable[str]) -> None:
        self.joint = joint
        self.arm_joints = tuple(arm_joints)
        self.locked = tuple(locked)
        super().__init__(
            f"joint {joint!r} is neither in an arm nor locked; lock it (give its value) or add it "
            f"to an arm. Arm joints: {', '.join(self.arm_joints) or '(none)'}; "
            f"locked: {', '.join(self.locked) or '(none)'}"
        )


class IKError(ModelError):
    """Inverse kinematics could not put an end-effector on its grasp frame.

    Attributes:
        arm: Name of the arm.
        residual: Norm of the pose error (log6, m and rad mixed) it reached.
        iterations: Iterations it used.
    """

    def __init__(self, arm: str, residual: float, iterations: int, reason: str = "") -> None:
        self.arm = arm
        self.residual = residual
        self.iterations = iterations
        super().__init__(
            f"arm {arm!r}: {reason or 'the grasp frame is unreachable from the seed posture'} "
            f"(residual {residual:.3e} after {iterations} iterations)"
        )


class SingularConfiguration(IKError):
    """An arm whose grasp Jacobian is (nearly) singular at its initial configuration.

    Attributes:
        sigma_min: Smallest singular value of the arm's end-effector Jacobian.
        threshold: The smallest value accepted.
    """

    def __init__(self, arm: str, residual: float, iterations: int, sigma_min: float, threshold: float) -> None:
        self.sigma_min = sigma_min
        self.threshold = threshold
        super().__init__(
            arm, residual, iterations,
            f"singular initial configuration: the smallest singular value of the end-effector "
            f"Jacobian is {sigma_min:.3e} < {threshold:.0e}; move the object or change the seed",
        )


class RankDeficientTask(ModelError):
    """The controller's task rows (or the grasp constraints) have lost rank.

    Raised when the object task, the internal-wrench rows and the station keeping cannot all
    be met by the inputs: for example two 6-D grasps on arms that cannot leave a plane.

    Attributes:
        what: Which matrix lost rank (``"task"`` or ``"grasp constraints"``).
        rank: Its numerical rank.
        rows: Its number of rows.
        singular_values: Its singular values, largest first.
    """

    def __init__(self, what: str, rank: int, rows: int, singular_values: Iterable[float], hint: str = "") -> None:
        self.what = what
        self.rank = rank
        self.rows = rows
        self.singular_values = tuple(float(s) for s in singular_values)
        smallest = ", ".join(f"{s:.2e}" for s in self.singular_values[-3:])
        super().__init__(
            f"the {what} matrix has rank {rank} of {rows} rows (smallest singular values {smallest}); "
            + (hint or "the inputs cannot meet every task row: check that the arms can move the object "
                       "in every direction, or use rank_fallback='damped'")
        )


class ControllerError(CoopidError):
    """A controller returned something that is not the inputs the plant takes.

    Attributes:
        controller: The controller's name (its ``describe()["type"]``, or its class).
        t: The time of the call [s].
    """

    def __init__(self, controller: str, t: float, problem: str, expected: str) -> None:
        self.controller, self.t = controller, t
        super().__init__(f"controller {controller} at t = {t:.4g} s returned {problem}; expected {expected}")


class TuningWarning(UserWarning):
    """A tuning that runs but whose result says little (a task with nothing to tune)."""
