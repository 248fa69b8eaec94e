"""Hybrid A*'s goal test: the tightened goal region a node must reach, and the fine re-check of a path ending there."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.footprint_kernels import trailer_axle_of
from stack.core.vehicle import VehicleParams
from stack.planning.safety import SafetyChecker


def precise_goal(goal: Goal, cfg: PlannerConfig) -> Goal:
    """The goal with its tolerance tightened to the planner's ``goal_position`` and ``goal_yaw``."""
    tol = GoalTolerance(min(goal.tolerance.position, cfg.goal_position), min(goal.tolerance.yaw, cfg.goal_yaw))
    return Goal(goal.x, goal.y, goal.yaw, tol)


@njit(cache=True)
def in_goal_of(tx, ty, yaw, region):  # pragma: no cover - compiled
    """:func:`stack.core.goal.in_goal` on numbers: whether the trailer axle at ``(tx, ty)`` with yaw ``yaw`` is
    within ``region = (x, y, yaw, position tolerance, yaw tolerance)``."""
    yaw_error = abs((yaw - region[2] + math.pi) % (2.0 * math.pi) - math.pi)  # wrap_angle of one number
    return math.hypot(tx - region[0], ty - region[1]) <= region[3] and yaw_error <= region[4]


@dataclass(frozen=True, slots=True)
class GoalTest:
    """Whether a node is a goal, and whether a path that ends there is accepted."""

    goal: Goal
    """The tightened goal (:func:`precise_goal`)."""
    safety: SafetyChecker
    """The checks the path is re-run through."""
    dt: float
    """Sampling period of paths [s]."""
    substeps: int
    """Sub-steps per sample of the fine re-check."""
    vehicle: VehicleParams
    """The rig."""

    def reached(self, x: np.ndarray) -> bool:
        """Whether the trailer of state ``x`` is inside the tightened goal region (:func:`in_goal_of`)."""
        tx, ty = trailer_axle_of(*np.asarray(x, dtype=float).tolist(), self.vehicle.hitch_offset,
                                 self.vehicle.trailer_wheelbase)
        return bool(in_goal_of(tx, ty, float(x[3]), self.region))

    @property
    def region(self) -> np.ndarray:
        """The tightened goal as ``(x, y, yaw, position tolerance, yaw tolerance)``, for :func:`in_goal_of`."""
        g = self.goal
        return np.array([g.x, g.y, g.yaw, g.tolerance.position, g.tolerance.yaw])

    def accept(self, path: tuple[np.ndarray, np.ndarray]) -> bool:
        """Whether ``path = (x[N, 4], u[N, 2])`` passes the fine re-check between its samples."""
        return self.safety.recheck(path[0], path[1], self.dt, self.substeps)
