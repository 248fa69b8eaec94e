"""Hybrid A*'s node type and the closed-set cell it falls in."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import PlannerConfig
from stack.core.kinematics import trailer_axle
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
    """The closed-set cell of state ``x``: trailer axle position, trailer yaw and hitch angle, binned."""
    t = trailer_axle(x, p)
    return (int(math.floor(t[0] / cfg.xy_resolution)), int(math.floor(t[1] / cfg.xy_resolution)),
            int(math.floor(wrap_angle(x[3]) / cfg.yaw_resolution)),
            int(math.floor(wrap_angle(x[2] - x[3]) / cfg.hitch_resolution)))
