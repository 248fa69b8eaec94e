"""Hybrid A*'s node type and the closed-set cell it falls in."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.config import PlannerConfig
from stack.core.kinematics import trailer_axle_xy
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class Node:
    """A search node: the state at the end of the branch that reached it."""

    state: np.ndarray
    """(x_r, y_r, psi1, psi2) at the node."""
    parent: int
    """Index of the parent node, -1 at the start."""
    g: float
    """Cost to come [m-equivalent]."""
    steer: float
    """Steering parameter of the branch (virtual steer in reverse, front steer forward) [rad]."""
    gear: int
    """-1 reverse, +1 forward, 0 at the start."""
    branch: np.ndarray
    """``[S + 1, 4]`` states of the branch, row 0 the parent's state."""
    inputs: np.ndarray
    """``[S, 2]`` inputs held over each sample of the branch."""


def cell_key(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> tuple[int, int, int, int]:
    """The closed-set cell of state ``x``: trailer axle position, trailer yaw and hitch angle, binned.

    On Python floats with the ``math`` module as the model's math namespace: the search asks this of every
    child, and numpy's per-call overhead on four numbers was ten times the arithmetic (measured).
    """
    x_r, y_r, psi1, psi2 = (float(v) for v in x)
    tx, ty = trailer_axle_xy(x_r, y_r, psi1, psi2, p, math)
    return (math.floor(tx / cfg.xy_resolution), math.floor(ty / cfg.xy_resolution),
            math.floor(_wrap(psi2) / cfg.yaw_resolution), math.floor(_wrap(psi1 - psi2) / cfg.hitch_resolution))


def _wrap(a: float) -> float:
    """:func:`stack.core.angles.wrap_angle` of one float: to [-pi, pi)."""
    return (a + math.pi) % (2.0 * math.pi) - math.pi
