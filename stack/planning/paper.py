"""The paper's Hybrid A* (Cao et al., Section IV), reproduced as published.

Three reverse primitives per node at the extremes and the middle of the admissible virtual steer range
(eqs. 15-17), each a constant ``(v_r, delta_f)`` from eqs. (9)-(10) at its start held for ``T`` seconds;
the cost of eqs. (12)-(14) ranks a priority queue (greedy: the trailer-pose distance plus a small
per-action term, no closed set); branches are checked with the centre-line test on the inflated map.
The search ends when a branch ends inside the goal tolerance.
"""

from __future__ import annotations

import heapq
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import Goal, PlannerConfig, StartPose
from stack.core.footprint import centreline_points
from stack.core.goal import in_goal
from stack.core.grid import centreline_collides, inflate, rasterise
from stack.core.inverse import admissible_virtual_steer, rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.kinematics import rollout, state_from_trailer, trailer_axle
from stack.core.plan import Plan, PlanningFailed, PlanStats
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning.assemble import ExploredLog, assemble_plan


@dataclass(frozen=True, slots=True)
class QueueEntry:
    """One partial path (Table IV). The overall trajectory and input history are reached via ``parent``."""

    state: np.ndarray
    """Terminal node state (x_r, y_r, psi1, psi2)."""
    parent: int
    """Index of the entry this branch grew from (-1 for the start)."""
    actions: int
    """N_A, the number of actions applied so far."""
    action: int
    """Which primitive produced this branch (0 max left, 1 max right, 2 intermediate; -1 for the start)."""
    branch: np.ndarray
    """Expanded branch trajectory ``[S, 4]`` including its first state."""
    inputs: np.ndarray
    """The branch's constant input ``(v_r, delta_f)``."""


def paper_cost(x: np.ndarray, actions: int, goal: Goal, cfg, p: VehicleParams) -> float:
    """Eqs. (12)-(14): quadratic trailer-pose distance plus K_A times the number of actions."""
    t = trailer_axle(x, p)
    e = np.array([t[0] - goal.x, t[1] - goal.y, wrap_angle(x[3] - goal.yaw)])
    return float(cfg.q_x * e[0] ** 2 + cfg.q_y * e[1] ** 2 + cfg.q_yaw * e[2] ** 2 + cfg.k_a * actions)


def primitive_inputs(x: np.ndarray, trailer_speed: float, p: VehicleParams) -> np.ndarray | None:
    """The three ``(v_r, delta_f)`` of Section IV-C at state ``x``, or None where no virtual steer is admissible."""
    hitch = x[2] - x[3]
    lo, hi = admissible_virtual_steer(hitch, p)
    if lo > hi:
        return None
    delta_t = np.array([hi, lo, 0.5 * (lo + hi)])
    v_r = rear_speed_for_trailer_speed(trailer_speed, hitch, delta_t)
    return np.stack((v_r, steer_for_virtual(hitch, delta_t, p)), axis=-1)


def plan_paper(world: World, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
               clock: Callable[[], float] = time.perf_counter) -> Plan:
    """Plan with the paper's algorithm; raises :class:`PlanningFailed` with the reason."""
    t0 = clock()
    pc = cfg.paper
    inflated = inflate(rasterise(world), vehicle.inflation_radius)
    steps = max(1, int(round(pc.step_time / cfg.sample_dt)))
    dt = pc.step_time / steps
    log = ExploredLog()
    expansions = 0

    def stats(reason: str) -> PlanStats:
        return PlanStats("paper", reason, expansions, log.count, clock() - t0)

    x0 = state_from_trailer(start.x, start.y, start.yaw, start.hitch, vehicle)
    if centreline_collides(inflated, centreline_points(x0, vehicle, pc.centreline_spacing)):
        raise PlanningFailed(stats("start_in_collision"), log.tree())
    entries = [QueueEntry(x0, -1, 0, -1, x0[None, :], np.zeros(2))]
    queue = [(paper_cost(x0, 0, goal, pc, vehicle), 0)]
    while queue:
        if expansions >= cfg.max_expansions or clock() - t0 > cfg.time_budget:
            raise PlanningFailed(stats("budget"), log.tree())
        _, idx = heapq.heappop(queue)
        node = entries[idx]
        expansions += 1
        u = primitive_inputs(node.state, pc.trailer_speed, vehicle)
        if u is None:
            continue
        traj = rollout(node.state, u, dt, steps, vehicle)  # [steps + 1, 3, 4]
        hit = centreline_collides(inflated, centreline_points(traj[1:], vehicle, pc.centreline_spacing)).any(axis=0)
        log.add(traj.swapaxes(0, 1), hit, vehicle)
        for k in np.nonzero(~hit)[0]:
            end = traj[-1, k]
            entries.append(QueueEntry(end, idx, node.actions + 1, int(k), traj[:, k], u[k]))
            if in_goal(end, goal, vehicle):
                return assemble_plan(entries, len(entries) - 1, dt, log.tree(), stats("found"))
            heapq.heappush(queue, (paper_cost(end, node.actions + 1, goal, pc, vehicle), len(entries) - 1))
    raise PlanningFailed(stats("unreachable"), log.tree())
