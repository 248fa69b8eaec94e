"""Hybrid A* over trailer-centred states: cost-to-come plus an obstacle-aware cost-to-go, a closed set,
virtual-steer reverse primitives (optionally forward ones), hard safety checks and goal connections.

This module only sets the search up and answers the loop's questions (:class:`HybridSpace`); the loop
(:mod:`~stack.planning.search`), the node type (:mod:`~stack.planning.node`), the expansion
(:mod:`~stack.planning.expansion`), the cost (:mod:`~stack.planning.cost`), the goal test
(:mod:`~stack.planning.goal_test`), the analytic expansion (:mod:`~stack.planning.shot`), the heuristics
and the safety checks live in modules of their own.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from stack.core.config import Goal, PlannerConfig, StartPose
from stack.core.footprint import self_overlap, trailer_polygon
from stack.core.kinematics import state_from_trailer, trailer_axle, trailer_axle_xy
from stack.core.map_context import MapContext
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker
from stack.planning.assemble import ExploredLog, conclude, join_branches, with_stops
from stack.planning.cost import cost_weights, priority
from stack.planning.expansion import expand, forward_kernel, primitive_kernel
from stack.planning.goal_test import GoalTest, precise_goal
from stack.planning.heuristic import CostToGoGrids, Heuristic, build_heuristic, prune_radius
from stack.planning.node import Node, cell_key, cell_resolutions
from stack.planning.score_kernel import score_children
from stack.planning.drive_kernel import DriveKernel, ForwardKernel, SearchKernels
from stack.planning.safety import SafetyChecker
from stack.planning.search import BestFirst, Budget, Path, SearchEnd, best_first
from stack.planning.curve_length import CurveLength
from stack.planning.line_shot import LOOK_AHEADS, LineKernel, line_shot
from stack.planning.primitives import holds_virtual_steer
from stack.planning.pull_shot import PULL_AFTER, PullTries, connection_cost, pull_shot
from stack.planning.shot import goal_shot, shot_due, shot_kernel, shot_lengths, shot_radii


@dataclass(frozen=True, slots=True)
class HybridSpace:
    """Hybrid A*'s answers to the search loop: cells, goal connection, expansion with cost, goal test."""

    cfg: PlannerConfig
    """The planner's tunables."""
    vehicle: VehicleParams
    """The rig."""
    safety: SafetyChecker
    """The vetoes every branch and connection passes."""
    heuristic: Heuristic
    """Cost-to-go towards the goal."""
    goal: GoalTest
    """The tightened goal and the fine re-check."""
    radii: tuple[float, ...]
    """Turning radii of the goal connections [m]."""
    log: ExploredLog
    """Where every simulated branch is recorded (local to this search)."""
    kernel: DriveKernel
    """The CasADi rollout of a node's reverse primitives."""
    shot_kernel: DriveKernel
    """The CasADi rollout of the goal connections' words."""
    forward: ForwardKernel | None
    """The CasADi rollout of a node's forward primitives (None when only reverse gear is allowed)."""
    shot_lengths: tuple[CurveLength, ...]
    """The shortest Dubins lengths at each of ``radii``: a goal connection's early skip."""
    line_kernel: LineKernel | None
    """The CasADi rollout of the goal connection along the goal's line (None when ``cfg.line_shot`` is off)."""
    score_args: tuple
    """Every argument of :func:`~stack.planning.score_kernel.score_children` after the parent's, gathered once."""
    pull_tries: PullTries
    """The pull-out connections this search may still try (local to it)."""

    def key(self, node: Node) -> tuple[int, int, int, int]:
        """The node's closed-set cell."""
        return node.cell

    def connect(self, nodes: list[Node], idx: int, expansions: int) -> Path | None:
        """A reverse Dubins connection from ``nodes[idx]`` to the goal when one is due, else one along the goal's line
        (:mod:`~stack.planning.line_shot`, when ``cfg.line_shot``), else, with both gears, a pull forward and one
        along the line (:mod:`~stack.planning.pull_shot`), if it is safe. A pull-out is held back, not returned
        (:meth:`settle`), and a later connection is returned only where it is cheaper than the one held."""
        node, p, g = nodes[idx], self.vehicle, self.goal.goal
        tx, ty = trailer_axle_xy(*node.state.tolist(), p, math)
        if not shot_due(expansions, math.hypot(tx - g.x, ty - g.y), self.cfg):
            return None
        shot = goal_shot(node.state, g, self.radii, self.cfg.speed, self.cfg.sample_dt, self.safety, p,
                         kernel=self.shot_kernel, shortest=self.shot_lengths)
        if shot is None and self.line_kernel is not None:
            shot = line_shot(node.state, g, self.cfg.speed, self.cfg.sample_dt, self.safety, p, self.line_kernel)
        pulled = False
        if shot is None and self.line_kernel is not None and self.cfg.allow_forward and self.cfg.pull_shot \
                and expansions > PULL_AFTER:
            shot = pull_shot(node.state, g, self.cfg.speed, self.cfg.sample_dt, self.safety, p, self.line_kernel,
                             self.pull_tries)
            pulled = True
        if shot is None:
            return None
        self.log.add(shot[0][None], np.zeros(1, dtype=bool))
        path = join_branches(nodes, Node(shot[0][-1], idx, node.g, 0.0, -1, shot[0], shot[1],
                                              cell_key(shot[0][-1], self.cfg, p)))
        if not self.goal.accept(path):
            return None
        if pulled:
            self.pull_tries.hold(path, self._cost(path), expansions)
            return None
        return self._cheaper(path)

    def children(self, nodes: list[Node], idx: int) -> Iterator[tuple[Node, float]]:
        """The admissible branches of ``nodes[idx]`` with a finite cost-to-go, each with its priority."""
        node = nodes[idx]
        for b, clearance in expand(node.state, self.cfg, self.vehicle, self.safety, self.log, self.kernel,
                                   self.forward):
            ends = b.x[:, -1]
            g, axle, cells, in_goal, h2d = score_children(ends, b.steer, b.gear, clearance, node.g, node.gear,
                                                          node.steer, *self.score_args)
            h = np.maximum(h2d, self.heuristic.pose(axle, ends[:, 3]))
            # Python numbers from here on: indexing arrays child by child cost more than the children's arithmetic.
            rows = zip(g.tolist(), h.tolist(), b.steer.tolist(), b.gear.tolist(), cells.tolist(), in_goal.tolist())
            for k, (gk, hk, steer, gear, cell, at_goal) in enumerate(rows):
                if math.isfinite(hk):
                    child = Node(ends[k], idx, gk, steer, gear, b.x[k], b.u[k], tuple(cell), at_goal)
                    yield child, priority(gk, hk, self.cfg)

    def arrive(self, nodes: list[Node], child: Node) -> Path | None:
        """The path to ``child`` when its trailer is in the goal and the path passes the fine re-check."""
        if not child.in_goal:
            return None
        path = join_branches(nodes, child)
        return self._cheaper(path) if self.goal.accept(path) else None

    def _cost(self, path: Path) -> float:
        """What ``path`` costs from the start, as pull-outs are compared
        (:func:`~stack.planning.pull_shot.connection_cost`)."""
        return connection_cost(path[1], self.cfg.sample_dt, 0, self.cfg.forward_penalty, self.cfg.gear_change_penalty)

    def _cheaper(self, path: Path) -> Path:
        """``path``, or the pull-out held back where that is cheaper."""
        return path if self.pull_tries.held is None else self.pull_tries.cheaper(path, self._cost(path))

    def settle(self, priority: float, expansions: int) -> Path | None:
        """The pull-out connection held back, once it is due (:meth:`~stack.planning.pull_shot.PullTries.due`)."""
        return self.pull_tries.due(priority, expansions)


def invalid_ends(checker: FootprintChecker, x0: np.ndarray, hitch: float, goal: Goal,
                 p: VehicleParams) -> str | None:
    """Why the problem has no solution before any search ('start_in_collision', 'goal_in_collision'), or None."""
    if checker.clearance(x0) < 0.0 or self_overlap(x0, p) or abs(hitch) > p.max_hitch:
        return "start_in_collision"
    if checker.polygon_clearance(trailer_polygon(state_from_trailer(goal.x, goal.y, goal.yaw, 0.0, p), p)) < 0.0:
        return "goal_in_collision"
    return None


SECOND_OPINION_AFTER = 2000
"""In reverse gear only, a search still going after this many expansions asks a second opinion: a search under the
pose bound of the search with both gears (:func:`_second_opinion`), for at most :data:`SECOND_OPINION_SPAN`
expansions, before it goes on itself. The starts of bench/planner.py's reverse grids that the first search solves
take at most 303 expansions with the default rig, 257 with a 3.5 m trailer and 343 with the compact_utility preset;
``three_point``'s starts facing away from the bay, up to 3615 (measured)."""
SECOND_OPINION_SPAN = 500
"""The second opinion's expansions at most; where it does not plan, the first search goes on (``three_point``'s
reverse-only starts, measured: restarted for good, at least four of them ran out of budget)."""


def _second_opinion(space: HybridSpace, root: Node, heuristic: Heuristic, spent: int, cfg: PlannerConfig,
                    clock: Callable[[], float], t0: float) -> SearchEnd:
    """A search from ``root`` under ``heuristic`` for at most :data:`SECOND_OPINION_SPAN` expansions of what is
    left of the budget after ``spent``.

    The reverse Dubins bound at the trailer's steady-turn radius, a true lower bound in reverse, can hold the
    search in a basin: a 3.5 m trailer from one kerbside start ran out of its 20000 expansions, while the
    Reeds-Shepp length at the goal connections' radius, which the search with both gears uses, led it to a
    reverse-only plan in 29 (measured). Used from the start, that bound cost the bay grids up to 2137 expansions
    and one failure (measured), so it is the second opinion, not the first.
    """
    h = float(heuristic(trailer_axle(root.state, space.vehicle)[None], np.array([root.state[3]]))[0])
    if not math.isfinite(h):
        return SearchEnd(None, "unreachable", 0)
    budget = Budget(min(SECOND_OPINION_SPAN, cfg.max_expansions - spent), cfg.time_budget, clock, t0)
    return best_first(dataclasses.replace(space, heuristic=heuristic, pull_tries=PullTries()), root,
                      priority(0.0, h, cfg), budget)


def plan_hybrid_astar(world: MapContext, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
                      clock: Callable[[], float] = time.perf_counter, kernels: SearchKernels | None = None,
                      grids: CostToGoGrids | None = None) -> Plan:
    """Plan a reverse (optionally also forward) path; raises :class:`PlanningFailed` with the reason.

    ``kernels`` keeps the CasADi rollouts and ``grids`` the 2-D cost-to-go for the next search (fresh ones when
    None).
    """
    t0 = clock()
    kernels = kernels if kernels is not None else SearchKernels()
    grids = grids if grids is not None else CostToGoGrids()  # the second opinion reads the same 2-D grid
    p, log = vehicle, ExploredLog(vehicle)
    safety = SafetyChecker.build(world, cfg)
    x0 = state_from_trailer(start.x, start.y, start.yaw, start.hitch, p)
    reason = invalid_ends(world.checker, x0, start.hitch, goal, p)
    if reason is not None:
        return conclude("hybrid_astar", SearchEnd(None, reason, 0), cfg.sample_dt, log, clock() - t0)
    radii = shot_radii(p, cfg.shot_steer_fraction)

    def heuristic_for(reverse_only: bool) -> Heuristic:
        return build_heuristic(world.field, (goal.x, goal.y, goal.yaw), prune_radius(p, cfg, world.field.resolution),
                               p.trailer_wheelbase / math.tan(p.max_virtual_steer), reverse_only, max(radii), grids)

    heuristic = heuristic_for(not cfg.allow_forward)
    h0 = float(heuristic(trailer_axle(x0, p)[None], np.array([x0[3]]))[0])
    if not math.isfinite(h0):
        return conclude("hybrid_astar", SearchEnd(None, "unreachable", 0), cfg.sample_dt, log, clock() - t0)
    goal_test = GoalTest(precise_goal(goal, cfg), safety, cfg.sample_dt, cfg.recheck_substeps, p)
    space = HybridSpace(cfg, p, safety, heuristic, goal_test,
                        radii, log, primitive_kernel(cfg, p, kernels),
                        shot_kernel(p, cfg.sample_dt, len(radii), kernels),
                        forward_kernel(cfg, p, kernels) if cfg.allow_forward else None, shot_lengths(radii),
                        # The line connection steers through the virtual steer (eq. 10), which only a rig holding it
                        # can realise (:func:`~stack.planning.primitives.holds_virtual_steer`).
                        kernels.line(p, cfg.sample_dt, len(LOOK_AHEADS)) if cfg.line_shot and holds_virtual_steer(p)
                        else None,
                        (cost_weights(cfg), p.hitch_offset, p.trailer_wheelbase, cell_resolutions(cfg),
                         goal_test.region, heuristic.cost2d, heuristic.origin[0], heuristic.origin[1],
                         heuristic.resolution), PullTries())
    root = Node(x0, -1, 0.0, 0.0, 0, x0[None], np.zeros((0, 2)), cell_key(x0, cfg, p))
    search = BestFirst(space, root, priority(0.0, h0, cfg))
    first = cfg.max_expansions if cfg.allow_forward else min(cfg.max_expansions, SECOND_OPINION_AFTER)
    end = search.run(Budget(first, cfg.time_budget, clock, t0))
    if end.reason == "budget" and end.expansions == first < cfg.max_expansions:
        second = _second_opinion(space, root, heuristic_for(False), end.expansions, cfg, clock, t0)
        if second.path is not None:
            end = SearchEnd(second.path, "found", end.expansions + second.expansions)
        else:  # the first search goes on, the second's expansions taken from its budget
            resumed = search.run(Budget(cfg.max_expansions - second.expansions, cfg.time_budget, clock, t0))
            end = SearchEnd(resumed.path, resumed.reason, resumed.expansions + second.expansions)
    if end.path is not None:
        end = dataclasses.replace(end, path=with_stops(end.path, cfg.sample_dt, p.max_steer_rate))
    return conclude("hybrid_astar", end, cfg.sample_dt, log, clock() - t0)
