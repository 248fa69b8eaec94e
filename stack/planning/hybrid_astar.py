"""Hybrid A* over trailer-centred states: cost-to-come plus an obstacle-aware cost-to-go, a closed set,
virtual-steer reverse primitives (optionally forward ones), hard safety checks and goal connections.

The search loop knows only the queue, the closed set and the stop test; primitives, heuristics, safety
and the goal connection live in their own modules.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import Goal, GoalTolerance, PlannerConfig, StartPose
from stack.core.footprint import self_overlap, trailer_polygon
from stack.core.goal import in_goal
from stack.core.grid import distance_field, rasterise
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.plan import Plan, PlanningFailed, PlanStats
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.planning.assemble import ExploredLog, assemble_plan
from stack.planning.heuristic import build_heuristic
from stack.planning.primitives import forward_rollout, reverse_rollout, virtual_steer_set
from stack.planning.safety import SafetyChecker
from stack.planning.shot import goal_shot, shot_radii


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


def _cell(x: np.ndarray, cfg: PlannerConfig, p: VehicleParams) -> tuple[int, int, int, int]:
    t = trailer_axle(x, p)
    return (int(math.floor(t[0] / cfg.xy_resolution)), int(math.floor(t[1] / cfg.xy_resolution)),
            int(math.floor(wrap_angle(x[3]) / cfg.yaw_resolution)),
            int(math.floor(wrap_angle(x[2] - x[3]) / cfg.hitch_resolution)))


def _precise(goal: Goal, cfg: PlannerConfig) -> Goal:
    tol = GoalTolerance(min(goal.tolerance.position, cfg.goal_position), min(goal.tolerance.yaw, cfg.goal_yaw))
    return Goal(goal.x, goal.y, goal.yaw, tol)


def plan_hybrid_astar(world: World, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
                      clock: Callable[[], float] = time.perf_counter) -> Plan:
    """Plan a reverse (optionally also forward) path; raises :class:`PlanningFailed` with the reason."""
    t0 = clock()
    p = vehicle
    log = ExploredLog()
    expansions = 0

    def fail(reason: str):
        raise PlanningFailed(PlanStats("hybrid_astar", reason, expansions, log.count, clock() - t0), log.tree())

    footprint = FootprintChecker.build(world, p)
    safety = SafetyChecker.build(footprint, cfg.safety_margin)
    x0 = state_from_trailer(start.x, start.y, start.yaw, start.hitch, p)
    if footprint.clearance(x0) < 0.0 or self_overlap(x0, p) or abs(start.hitch) > p.max_hitch:
        fail("start_in_collision")
    goal_body = trailer_polygon(state_from_trailer(goal.x, goal.y, goal.yaw, 0.0, p), p)
    if footprint.polygon_clearance(goal_body) < 0.0:
        fail("goal_in_collision")
    precise = _precise(goal, cfg)
    min_radius = p.trailer_wheelbase / math.tan(p.max_virtual_steer)
    radii = shot_radii(p, cfg.shot_steer_fraction)
    heuristic = build_heuristic(distance_field(rasterise(world)), (goal.x, goal.y, goal.yaw),
                                cfg.heuristic_clearance * 0.5 * p.trailer_width, min_radius, not cfg.allow_forward)
    dt = cfg.sample_dt
    steps = max(1, int(round(cfg.step_length / (cfg.speed * dt))))

    nodes = [Node(x0, -1, 0.0, 0.0, 0, x0[None], np.zeros((0, 2)))]
    h0 = float(heuristic(trailer_axle(x0, p)[None], np.array([x0[3]]))[0])
    if not math.isfinite(h0):
        fail("unreachable")
    queue = [(cfg.heuristic_weight * h0, 0)]
    best_g = {_cell(x0, cfg, p): 0.0}
    closed: set = set()

    def finish(last: int) -> Plan | None:
        """The plan ending at node ``last`` if it passes the fine re-check."""
        plan = assemble_plan(nodes, last, dt, log.tree(),
                             PlanStats("hybrid_astar", "found", expansions, log.count, clock() - t0))
        return plan if safety.recheck(plan.x, plan.u, dt, cfg.recheck_substeps) else None

    while queue:
        if expansions >= cfg.max_expansions or clock() - t0 > cfg.time_budget:
            fail("budget")
        _, idx = heapq.heappop(queue)
        node = nodes[idx]
        key = _cell(node.state, cfg, p)
        if key in closed:
            continue
        closed.add(key)
        expansions += 1
        x = node.state
        tr = trailer_axle(x, p)
        if math.hypot(tr[0] - goal.x, tr[1] - goal.y) < cfg.shot_radius or expansions % cfg.shot_every == 1:
            shot = goal_shot(x, precise, radii, cfg.speed, dt, safety, p)
            if shot is not None:
                log.add(shot[0][None], np.zeros(1, dtype=bool), p)
                nodes.append(Node(shot[0][-1], idx, node.g, 0.0, -1, shot[0], shot[1]))
                plan = finish(len(nodes) - 1)
                if plan is not None:
                    return plan
                nodes.pop()
        rolls = [reverse_rollout(x, virtual_steer_set(x[2] - x[3], cfg.primitives, p), cfg.speed, dt, steps, p)]
        if cfg.allow_forward:
            rolls.append(forward_rollout(x, cfg.primitives, cfg.speed, dt, steps, p))
        for roll in rolls:
            if len(roll.steer) == 0:
                continue
            ok = roll.feasible.copy()
            ok[ok] = safety.safe(roll.x[ok][:, 1:])
            log.add(roll.x, ~ok, p)
            if not ok.any():
                continue
            ends = roll.x[ok, -1]
            h = heuristic(trailer_axle(ends, p), ends[:, 3])
            for j, k in enumerate(np.nonzero(ok)[0]):
                if not math.isfinite(h[j]):
                    continue
                gear = int(roll.gear[k])
                g = node.g + cfg.step_length * (cfg.forward_penalty if gear > 0 else 1.0)
                g += cfg.steer_penalty * abs(roll.steer[k]) * cfg.step_length
                if node.gear == gear:
                    g += cfg.steer_change_penalty * abs(roll.steer[k] - node.steer)
                elif node.gear != 0:
                    g += cfg.gear_change_penalty
                child = Node(roll.x[k, -1], idx, g, float(roll.steer[k]), gear, roll.x[k], roll.u[k])
                ckey = _cell(child.state, cfg, p)
                if ckey in closed or best_g.get(ckey, math.inf) <= g:
                    continue
                best_g[ckey] = g
                nodes.append(child)
                if in_goal(child.state, precise, p):
                    plan = finish(len(nodes) - 1)
                    if plan is not None:
                        return plan
                heapq.heappush(queue, (g + cfg.heuristic_weight * float(h[j]), len(nodes) - 1))
    fail("unreachable")
