"""Planners: the paper's Hybrid A* and (the default) a complete Hybrid A* over trailer states."""

from __future__ import annotations

import time
from typing import Callable

from stack.core.config import Goal, PlannerConfig, StartPose
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.paper import plan_paper


def plan(world: World, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
         clock: Callable[[], float] = time.perf_counter) -> Plan:
    """Plan with the configured algorithm; raises :class:`stack.core.plan.PlanningFailed`."""
    if cfg.algorithm == "hybrid_astar":
        return plan_hybrid_astar(world, vehicle, start, goal, cfg, clock)
    if cfg.algorithm == "paper":
        return plan_paper(world, vehicle, start, goal, cfg, clock)
    raise ValueError(f"unknown planner algorithm {cfg.algorithm!r}")
