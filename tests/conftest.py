"""Shared fixtures: the paper's system for each base mode, built once per session."""

from __future__ import annotations

import math

import numpy as np
import pytest

import coopid


@pytest.fixture(scope="session", params=coopid.BASE_MODES)
def any_system(request) -> coopid.System:
    """The paper's system on each base mode in turn."""
    return coopid.load_system("paper", base=request.param)


@pytest.fixture(scope="session")
def fixed_system() -> coopid.System:
    return coopid.load_system("paper", base="fixed")


@pytest.fixture(scope="session")
def floating_system() -> coopid.System:
    return coopid.load_system("paper", base="floating")


@pytest.fixture(scope="session")
def flying_system() -> coopid.System:
    return coopid.load_system("paper", base="flying")


def open_loop_torque(t: float) -> np.ndarray:
    """A smooth open-loop torque profile of a few tens of N m for the six arm joints."""
    return np.array([20 * math.sin(3 * t), -15 * math.cos(2 * t), 10.0,
                     12 * math.sin(5 * t), 8.0, -10 * math.cos(4 * t)])


def consistent_velocity(system: coopid.System, seed: int = 0, scale: float = 0.5) -> np.ndarray:
    """A seeded random velocity projected onto the grasp constraints' null space."""
    rng = np.random.default_rng(seed)
    v = scale * rng.standard_normal(system.model.nv)
    Jc = coopid.compute_terms(system, system.q0, v).Jc
    return v - np.linalg.pinv(Jc) @ (Jc @ v)
