"""The paper's Hybrid A* (Cao et al., Section IV), reproduced as published.

Three reverse primitives per node at the extremes and the middle of the admissible virtual steer range
(eqs. 15-17), each a constant ``(v_r, delta_f)`` from eqs. (9)-(10) at its start held for ``T`` seconds (for a
hitch on or ahead of the rear axle, where eq. (10) fails, the hitch steering of
:func:`~stack.planning.primitives.reverse_command`);
the cost of eqs. (12)-(14) ranks a priority queue (greedy: the trailer-pose distance plus a small
per-action term, no closed set); branches are checked with the centre-line test on the inflated map.
The search ends when a branch ends inside the goal tolerance. The loop is the shared
:func:`stack.planning.search.best_first`, to which :class:`PaperSpace` gives no closed set and no goal
connection.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable, Iterator

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.config import Goal, PaperPlannerConfig, PlannerConfig, StartPose
from stack.core.footprint import centreline_points
from stack.core.goal import in_goal
from stack.core.grid import OccupancyGrid, centreline_collides
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.rig import hold_rollout
from stack.core.map_context import MapContext
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams
from stack.planning.assemble import ExploredLog, conclude, join_branches
from stack.planning.primitives import primitive_steer_range, reverse_command
from stack.planning.search import Budget, Path, SearchEnd, best_first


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
    lo, hi = primitive_steer_range(hitch, p)
    if lo > hi:
        return None
    delta_t = np.array([hi, lo, 0.5 * (lo + hi)])
    return np.stack(np.broadcast_arrays(*reverse_command(hitch, trailer_speed, delta_t, p)), axis=-1)


@dataclass(frozen=True, slots=True)
class PaperSpace:
    """The paper's answers to the search loop: no closed set, no goal connection, three primitives per node."""

    goal: Goal
    """The scenario's goal region."""
    cfg: PaperPlannerConfig
    """The paper's tunables."""
    vehicle: VehicleParams
    """The rig."""
    inflated: OccupancyGrid
    """The inflated map of the centre-line test."""
    steps: int
    """Samples per primitive."""
    dt: float
    """Sampling period [s]."""
    log: ExploredLog
    """Where every simulated branch is recorded (local to this search)."""

    def key(self, node: QueueEntry) -> None:
        """None: the paper's search has no closed set."""
        return None

    def connect(self, nodes: list[QueueEntry], idx: int, expansions: int) -> None:
        """None: the paper's search has no analytic expansion."""
        return None

    def children(self, nodes: list[QueueEntry], idx: int) -> Iterator[tuple[QueueEntry, float]]:
        """The primitives of ``nodes[idx]`` that pass the centre-line test, each ranked by eqs. (12)-(14)."""
        node, p, pc = nodes[idx], self.vehicle, self.cfg
        u = primitive_inputs(node.state, pc.trailer_speed, p)
        if u is None:
            return
        traj = hold_rollout(node.state, u, self.dt, self.steps, p)  # [steps + 1, 3, 4]
        hit = centreline_collides(self.inflated, centreline_points(traj[1:], p, pc.centreline_spacing)).any(axis=0)
        self.log.add(traj.swapaxes(0, 1), hit)
        for k in np.nonzero(~hit)[0]:
            end = traj[-1, k]
            child = QueueEntry(end, idx, node.actions + 1, int(k), traj[:, k], u[k])
            yield child, paper_cost(end, node.actions + 1, self.goal, pc, p)

    def arrive(self, nodes: list[QueueEntry], child: QueueEntry) -> Path | None:
        """The path to ``child`` when its trailer ends inside the goal tolerance."""
        return join_branches(nodes, child) if in_goal(child.state, self.goal, self.vehicle) else None

    def settle(self, priority: float, expansions: int) -> None:
        """None: the paper's search holds nothing back."""
        return None


def plan_paper(world: MapContext, vehicle: VehicleParams, start: StartPose, goal: Goal, cfg: PlannerConfig,
               clock: Callable[[], float] = time.perf_counter) -> Plan:
    """Plan with the paper's algorithm; raises :class:`PlanningFailed` with the reason."""
    t0 = clock()
    pc = cfg.paper
    steps = max(1, int(round(pc.step_time / cfg.sample_dt)))
    dt = pc.step_time / steps
    log = ExploredLog(vehicle)
    x0 = state_from_trailer(start.x, start.y, start.yaw, start.hitch, vehicle)
    if centreline_collides(world.inflated, centreline_points(x0, vehicle, pc.centreline_spacing)):
        return conclude("paper", SearchEnd(None, "start_in_collision", 0), dt, log, clock() - t0)
    space = PaperSpace(goal, pc, vehicle, world.inflated, steps, dt, log)
    root = QueueEntry(x0, -1, 0, -1, x0[None, :], np.zeros(2))
    end = best_first(space, root, paper_cost(x0, 0, goal, pc, vehicle),
                     Budget(cfg.max_expansions, cfg.time_budget, clock, t0))
    return conclude("paper", end, dt, log, clock() - t0)
