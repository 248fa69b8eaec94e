"""Planners: the paper's Hybrid A* and (the default) a complete Hybrid A* over trailer states, refined."""

from __future__ import annotations

import time
from typing import Callable

from stack.core.config import Goal, PlannerConfig, StartPose
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams
from stack.core.map_context import MapContext
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.paper import plan_paper
from stack.planning.refinement import refine
from stack.planning.refinement_problem import RefinementSolvers
from stack.planning.safety import clearance_cap

__all__ = ["RefinementSolvers", "clearance_cap", "plan"]


def plan(world: MapContext, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
         clock: Callable[[], float] = time.perf_counter, solvers: RefinementSolvers | None = None) -> Plan:
    """Plan with the configured algorithm, then refine the path into a drivable trajectory (``cfg.refine``).

    ``solvers`` keeps the refinement's built solvers for the next plan (a fresh set when None).

    Raises :class:`stack.core.plan.PlanningFailed` when the search finds nothing; a failed refinement keeps the
    search path and says why (``plan.refine``). The paper's planner is reproduced as published: its paths are
    not refined.
    """
    if cfg.algorithm == "hybrid_astar":
        search = plan_hybrid_astar(world, vehicle, start, goal, cfg, clock)
    elif cfg.algorithm == "paper":
        return plan_paper(world, vehicle, start, goal, cfg, clock)
    else:
        raise ValueError(f"unknown planner algorithm {cfg.algorithm!r}")
    if not cfg.refine.enabled:
        return search
    return refine(search, world, vehicle, goal, cfg.refine, clock, solvers)
