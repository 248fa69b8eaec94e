"""Planners: the paper's Hybrid A* and (the default) a complete Hybrid A* over trailer states, refined."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

from stack.core.config import Goal, PlannerConfig, StartPose
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams
from stack.core.map_context import MapContext
from stack.optim.compiled import CodeCache
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.paper import plan_paper
from stack.planning.refinement import refine
from stack.planning.refinement_problem import RefinementSolvers
from stack.planning.drive_kernel import SearchKernels
from stack.planning.heuristic import CostToGoGrids
from stack.planning.safety import clearance_cap

__all__ = ["PlannerCache", "clearance_cap", "plan"]


@dataclass(slots=True)
class PlannerCache:
    """What planning builds once and reuses: the search's CasADi rollouts and cost-to-go grids, and the
    refinement's solvers.

    Whoever plans repeatedly owns one (a run and its replans, a benchmark); :meth:`default` compiles the
    refinement and the search's rollouts into the user's cache directory (see
    :class:`stack.optim.compiled.CodeCache`).
    """

    refinement: RefinementSolvers = field(default_factory=RefinementSolvers)
    kernels: SearchKernels = field(default_factory=SearchKernels)
    grids: CostToGoGrids = field(default_factory=CostToGoGrids)

    @staticmethod
    def default(notice: Callable[[str], None] = lambda s: None, code: CodeCache | None = None) -> "PlannerCache":
        """A cache compiling the refinement and the search's kernels into ``code`` (default the user's, its notices
        going to ``notice``)."""
        code = code if code is not None else CodeCache.default(notice)
        return PlannerCache(RefinementSolvers(code), SearchKernels(code))


def plan(world: MapContext, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
         clock: Callable[[], float] = time.perf_counter, cache: PlannerCache | None = None) -> Plan:
    """Plan with the configured algorithm, then refine the path into a drivable trajectory (``cfg.refine``).

    ``cache`` keeps what is built for a plan (the search's kernels, the refinement's solvers) for the next
    one (a fresh one when None).

    Raises :class:`stack.core.plan.PlanningFailed` when the search finds nothing; a failed refinement keeps the
    search path and says why (``plan.refine``). The paper's planner is reproduced as published: its paths are
    not refined.
    """
    cache = cache if cache is not None else PlannerCache()
    if cfg.algorithm == "hybrid_astar":
        search = plan_hybrid_astar(world, vehicle, start, goal, cfg, clock, cache.kernels, cache.grids)
    elif cfg.algorithm == "paper":
        return plan_paper(world, vehicle, start, goal, cfg, clock)
    else:
        raise ValueError(f"unknown planner algorithm {cfg.algorithm!r}")
    if not cfg.refine.enabled:
        return search
    return refine(search, world, vehicle, goal, cfg.refine, clock, cache.refinement)
