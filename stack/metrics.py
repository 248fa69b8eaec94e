"""Figures of merit computed from results (plans now, closed-loop runs later); plain dicts for JSON."""

from __future__ import annotations

import math

import numpy as np

from stack.core.config import Goal
from stack.core.goal import goal_errors
from stack.core.kinematics import trailer_axle
from stack.core.plan import Plan, PlanStats
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker


def path_length(xy: np.ndarray) -> float:
    """Length of a polyline ``[N, 2]`` [m]."""
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0


def plan_metrics(plan: Plan, goal: Goal, vehicle: VehicleParams, checker: FootprintChecker) -> dict:
    """The ``plan`` object of metrics.json for a found plan."""
    pos, yaw = goal_errors(plan.x[-1], goal, vehicle)
    hitch = plan.x[:, 2] - plan.x[:, 3]
    gears = plan.gear[plan.gear != 0]
    return {
        "found": True,
        "algorithm": plan.stats.algorithm,
        "reason": plan.stats.reason,
        "planning_time_s": plan.stats.planning_time_s,
        "expansions": plan.stats.expansions,
        "primitives": plan.stats.generated,
        "duration_s": float(plan.t[-1]),
        "length_m": path_length(trailer_axle(plan.x, vehicle)),
        "gear_changes": int(np.count_nonzero(np.diff(gears))) if len(gears) else 0,
        "goal_position_error_m": float(pos),
        "goal_yaw_error_deg": math.degrees(float(yaw)),
        "max_abs_hitch_deg": math.degrees(float(np.abs(hitch).max())),
        "max_abs_steer_deg": math.degrees(float(np.abs(plan.u[:, 1]).max())),
        "min_clearance_m": float(checker.clearance(plan.x).min()),
    }


def failed_plan_metrics(stats: PlanStats) -> dict:
    """The ``plan`` object of metrics.json when no plan was found."""
    return {"found": False, "algorithm": stats.algorithm, "reason": stats.reason,
            "planning_time_s": stats.planning_time_s, "expansions": stats.expansions,
            "primitives": stats.generated}
