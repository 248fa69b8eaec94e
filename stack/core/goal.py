"""Distance of the trailer to its goal pose."""

from __future__ import annotations

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import Goal
from stack.core.kinematics import trailer_axle
from stack.core.vehicle import VehicleParams


def goal_errors(x: np.ndarray, goal: Goal, p: VehicleParams) -> tuple[np.ndarray, np.ndarray]:
    """Trailer axle distance [m] and absolute trailer yaw error [rad] to the goal, for states ``x[..., 4]``."""
    t = trailer_axle(x, p)
    pos = np.hypot(t[..., 0] - goal.x, t[..., 1] - goal.y)
    yaw = np.abs(wrap_angle(x[..., 3] - goal.yaw))
    return pos, yaw


def in_goal(x: np.ndarray, goal: Goal, p: VehicleParams) -> np.ndarray:
    """Whether the trailer is within the goal tolerance ``[...]``."""
    pos, yaw = goal_errors(x, goal, p)
    return (pos <= goal.tolerance.position) & (yaw <= goal.tolerance.yaw)
