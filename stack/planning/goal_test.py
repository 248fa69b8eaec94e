"""Hybrid A*'s goal test: the tightened goal region a node must reach, and the fine re-check of a path ending there."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.kinematics import trailer_axle_xy
from stack.core.vehicle import VehicleParams
from stack.planning.safety import SafetyChecker


def precise_goal(goal: Goal, cfg: PlannerConfig) -> Goal:
    """The goal with its tolerance tightened to the planner's ``goal_position`` and ``goal_yaw``."""
    tol = GoalTolerance(min(goal.tolerance.position, cfg.goal_position), min(goal.tolerance.yaw, cfg.goal_yaw))
    return Goal(goal.x, goal.y, goal.yaw, tol)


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
        """Whether the trailer of state ``x`` is inside the tightened goal region (:func:`~stack.core.goal.in_goal`).

        On Python floats with the ``math`` module as the model's math namespace: the search asks this of every
        child, where numpy on one state took 40 us (measured).
        """
        x_r, y_r, psi1, psi2 = (float(v) for v in x)
        tx, ty = trailer_axle_xy(x_r, y_r, psi1, psi2, self.vehicle, math)
        g = self.goal
        yaw_error = abs((psi2 - g.yaw + math.pi) % (2.0 * math.pi) - math.pi)  # wrap_angle of one float
        return math.hypot(tx - g.x, ty - g.y) <= g.tolerance.position and yaw_error <= g.tolerance.yaw

    def accept(self, path: tuple[np.ndarray, np.ndarray]) -> bool:
        """Whether ``path = (x[N, 4], u[N, 2])`` passes the fine re-check between its samples."""
        return self.safety.recheck(path[0], path[1], self.dt, self.substeps)
