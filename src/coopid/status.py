"""Why a closed-loop run stopped: one status code and one sentence for every loop.

The Python loop of :func:`coopid.simulate`, the compiled engine (:mod:`coopid.engine`, whose
``coopid_engine.h`` declares the same values as ``CoopidStatus``; a test compares them) and the
fitness rollouts of :mod:`coopid.tuning` all end a run with one of these codes and describe it
with :func:`reason`, so a run that stops says the same thing whichever loop computed it.

>>> from coopid.status import Status, reason
>>> reason(Status.DIVERGED, 0.25)
'state diverged in the step from t = 0.2500 s'
"""

from __future__ import annotations

from enum import IntEnum

__all__ = ["Status", "reason"]


class Status(IntEnum):
    """How a closed-loop run ended (the values are the engine's ``CoopidStatus``)."""

    #: It ran to the end.
    OK = 0
    #: The grasp residual stayed above ``divergence_residual`` after a projection.
    GRASP_RESIDUAL = 1
    #: The controller returned a non-finite input.
    NONFINITE_INPUT = 2
    #: The state became non-finite, or some ``|v|`` exceeded ``max_state``, in a step.
    DIVERGED = 3
    #: The closed-chain dynamics (the KKT matrix, or M in a projection) were singular.
    SINGULAR = 4
    #: A controller called back from the engine raised (the error itself is raised to the caller).
    CONTROLLER_ERROR = 5


def reason(status: int, t: float, residual: float = 0.0) -> str:
    """The sentence that says why a run stopped ("" for :attr:`Status.OK`).

    Args:
        status: A :class:`Status` (or its integer value).
        t: Time of the sample where it stopped [s]; for :attr:`Status.DIVERGED`, the start
            of the step that diverged.
        residual: The grasp residual, for :attr:`Status.GRASP_RESIDUAL`.

    Returns:
        For example ``"state diverged in the step from t = 0.2500 s"``.
    """
    s = Status(status)
    if s is Status.OK:
        return ""
    if s is Status.GRASP_RESIDUAL:
        return f"grasp residual {residual:.2e} at t = {t:.4f} s after projection"
    if s is Status.NONFINITE_INPUT:
        return f"non-finite controller output at t = {t:.4f} s"
    if s is Status.DIVERGED:
        return f"state diverged in the step from t = {t:.4f} s"
    if s is Status.CONTROLLER_ERROR:
        return f"the controller raised an error at t = {t:.4f} s"
    return f"singular closed-chain dynamics at t = {t:.4f} s"
