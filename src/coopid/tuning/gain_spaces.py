"""Gain spaces: how a tuning's gene vectors map to the controller's gains.

A space has one kp and one kd shared by every controlled variable (``"paper"``, the paper's
two gains) or one per error component (``"per-variable"``), each optionally with the
station-keeping gains of a free-flying base (``"+base"``). Its size follows the system
(:meth:`GainSpace.for_system`): 3 components per gain in the plane (x, y, gamma; the base's
x, y, theta), 6 in space (x, y, z [m] and the rotation error about the world x, y, z axes
[rad], ``rx ry rz``). :data:`GAIN_SPACES` lists the planar spaces, whose gene names are the
paper's tuning records'.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from ..exceptions import InvalidArgument, UnknownName

if TYPE_CHECKING:  # pragma: no cover
    from ..system import System

__all__ = ["GAIN_SPACES", "PLANAR_AXES", "PLANAR_BASE_AXES", "GainSpace", "NamedGains", "gain_space"]

#: Error components of the gains in the plane: the object's x, y, gamma and the base's x, y, theta.
PLANAR_AXES = ("x", "y", "gamma")
PLANAR_BASE_AXES = ("x", "y", "theta")


@dataclass(frozen=True)
class GainSpace:
    """How a vector of genes maps to controller gains.

    A space has one gain per controlled error component (``per_variable``) or one shared
    gain for all of them. Its size follows the system (:meth:`for_system`): 3 components in
    the plane (x, y, gamma), 6 in space (position x y z [m] and orientation about the world
    x y z axes [rad], named ``rx ry rz``). The spaces of :data:`GAIN_SPACES` are the planar
    ones (the paper's).

    Attributes:
        name: Name of the parametrisation.
        genes: Name of each gene.
        per_variable: One kp and one kd per controlled error component instead of one.
        base: The genes include the free-flying base's station-keeping gains.
        axes: Names of the object's error components (the columns of the decoded gains).
        base_axes: Names of the base's error components.
    """

    name: str
    genes: tuple[str, ...]
    per_variable: bool
    base: bool
    axes: tuple[str, ...] = PLANAR_AXES
    base_axes: tuple[str, ...] = PLANAR_BASE_AXES

    @property
    def dim(self) -> int:
        """Number of genes."""
        return len(self.genes)

    @property
    def d(self) -> int:
        """Number of error components each decoded gain has (3 planar, 6 spatial)."""
        return len(self.axes)

    def for_system(self, system: System) -> GainSpace:
        """This parametrisation sized for ``system`` (itself for a planar system).

        Args:
            system: The loaded system; a spatial one has 6 error components per gain.

        Returns:
            The space with the system's error components (genes ``kp_x`` .. ``kp_rz`` per
            axis; ``kp``, ``kd`` shared).
        """
        if not system.spatial:
            return self if self.axes == PLANAR_AXES else _space(self.name, self.per_variable, self.base)
        names = tuple(system.error_names)
        return _space(self.name, self.per_variable, self.base, names, names)

    def decode(self, X: np.ndarray) -> dict[str, np.ndarray]:
        """Gains (P, d) each: kp, kd and, when the space has them, base_kp and base_kd.

        Args:
            X: Gene vectors (P, dim) (or one, (dim,)).

        Returns:
            The gains by name, one column per error component (a shared gene repeated).

        Raises:
            InvalidArgument: ``X`` does not have ``dim`` columns.
        """
        X = np.atleast_2d(np.asarray(X, dtype=float))
        if X.shape[1] != self.dim:
            raise InvalidArgument("genes", X.shape, f"(P, {self.dim}) for gain space {self.name!r} "
                                  f"({', '.join(self.genes)})")
        d = self.d
        w = d if self.per_variable else 1
        parts = [np.repeat(X[:, i * w : (i + 1) * w], d // w, axis=1) for i in range(self.dim // w)]
        out = {"kp": parts[0], "kd": parts[1]}
        if self.base:
            out["base_kp"], out["base_kd"] = parts[2], parts[3]
        return out


def _space(name: str, per_variable: bool, base: bool, axes: tuple[str, ...] = PLANAR_AXES,
           base_axes: tuple[str, ...] = PLANAR_BASE_AXES) -> GainSpace:
    genes: list[str] = []
    for g in ("kp", "kd"):
        genes += [f"{g}_{a}" for a in axes] if per_variable else [g]
    if base:
        for g in ("base_kp", "base_kd"):
            genes += [f"{g}_{a}" for a in base_axes] if per_variable else [g]
    return GainSpace(name, tuple(genes), per_variable, base, tuple(axes), tuple(base_axes))


#: The gain parametrisations: "paper" (one kp, one kd shared by every controlled variable),
#: "per-variable" (one kp and one kd per error component: 6 genes in the plane, 12 in space),
#: and the same with the free-flying base's station-keeping gains ("paper+base",
#: "per-variable+base"). Listed with their planar genes; :meth:`GainSpace.for_system` sizes
#: them for a spatial system.
GAIN_SPACES: dict[str, GainSpace] = {
    s.name: s for s in (
        _space("paper", False, False), _space("per-variable", True, False),
        _space("paper+base", False, True), _space("per-variable+base", True, True))
}


def gain_space(name: str | GainSpace, system: System | None = None) -> GainSpace:
    """A gain space by name, sized for ``system`` when given.

    Args:
        name: A key of :data:`GAIN_SPACES` or a :class:`GainSpace`.
        system: The system the gains are for (its error components); None: as listed.

    Returns:
        The :class:`GainSpace`.

    Raises:
        UnknownName: An unknown name.
    """
    if not isinstance(name, GainSpace):
        if name not in GAIN_SPACES:
            raise UnknownName("gain space", name, GAIN_SPACES)
        name = GAIN_SPACES[name]
    return name if system is None else name.for_system(system)


class NamedGains:
    """Gene values by name, in the space's order: both a named tuple and a read-only mapping.

    ``kp, kd = tuned.best_gains`` unpacks the values in order (as a tuple would);
    ``tuned.best_gains["kp"]`` and ``tuned.best_gains.kp`` read one by name; ``dict(g)``,
    ``{**g}``, :meth:`keys`, :meth:`values` and :meth:`items` give the names with their values.
    Iterating gives the values (not the names, unlike a dict): a gain set is read as numbers.

    Args:
        values: Names and values (a mapping, or pairs), in the gain space's order.

    Raises:
        InvalidArgument: A value that is not a real number.
    """

    __slots__ = ("_names", "_values")

    def __init__(self, values: Mapping[str, float] | Iterable[tuple[str, float]]) -> None:
        pairs = list(values.items() if isinstance(values, Mapping) else values)
        try:
            self._values = tuple(float(v) for _, v in pairs)
        except (TypeError, ValueError):
            raise InvalidArgument("values", values, "gene names with real values") from None
        self._names = tuple(str(k) for k, _ in pairs)

    def keys(self) -> tuple[str, ...]:
        """The gene names, in order."""
        return self._names

    def values(self) -> tuple[float, ...]:
        """The gene values, in order."""
        return self._values

    def items(self) -> tuple[tuple[str, float], ...]:
        """(name, value) pairs, in order."""
        return tuple(zip(self._names, self._values, strict=True))

    def as_dict(self) -> dict[str, float]:
        """A plain dict (what ``tuning.json`` stores)."""
        return dict(self.items())

    def __getitem__(self, key: str | int) -> float:
        if isinstance(key, str):
            try:
                return self._values[self._names.index(key)]
            except ValueError:
                raise UnknownName("gene", key, self._names) from None
        return self._values[key]

    def __getattr__(self, name: str) -> float:
        if name.startswith("_"):
            raise AttributeError(name)
        try:
            return self[name]
        except UnknownName:
            raise AttributeError(f"no gene {name!r}; genes: {', '.join(self._names)}") from None

    def __iter__(self) -> Iterator[float]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)

    def __contains__(self, name: object) -> bool:
        return name in self._names

    def __eq__(self, other: object) -> bool:
        if isinstance(other, NamedGains):
            return self.items() == other.items()
        if isinstance(other, Mapping):
            return self.as_dict() == dict(other)
        return NotImplemented

    def __hash__(self) -> int:
        return hash(self.items())

    def __repr__(self) -> str:
        return "NamedGains(" + ", ".join(f"{k}={v!r}" for k, v in self.items()) + ")"
