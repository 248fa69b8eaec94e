"""Goal connection with a shuffle: pull forward along the goal's line, stop, then reverse onto it
(:mod:`~stack.planning.line_shot`). Tried only with both gears allowed.

A trailer that has reached the bay's depth at the wrong heading cannot be turned on the spot in reverse: the
line connection turns it only as it travels, and there is no travel left. The search then shuffles inside the bay
with forward and reverse primitives, node by node: on ``three_point``'s worst start 928 of its 1820 expansions had
the trailer in the bay, a median 21 degrees off the goal's heading and 0.65 m from the goal along its line
(measured). Pulling forward lets the car straighten the trailer, which follows it (forward, a trailer is stable),
and gives the line connection the travel it needs. The car's rear axle pursues the goal's line forward for each of
:data:`PULLS`; the first pull after which the line connection stops at the goal, and whose forward leg passes the
safety checks, is the connection. It costs length (twice the pull), so the search tries it only once it has been at
work for a while (:data:`PULL_AFTER`), and holds it back a while longer in case it finds a cheaper way in
(:class:`PullTries`).
"""

from __future__ import annotations

import math

import numpy as np

from stack.core.config import Goal
from stack.core.kinematics import trailer_axle_xy
from stack.core.vehicle import VehicleParams
from stack.planning.line_shot import LATERAL, YAW, LineKernel, line_coordinates, line_shot
from stack.planning.primitives import drive
from stack.planning.safety import SafetyChecker
from stack.planning.search import Path

PULLS = (3.0, 5.0, 7.0)
"""How far forward [m] the car pulls before it reverses onto the line, shortest first (each costs twice its length).
With 2.5 and 4.5 m and a 3 m look-ahead the trailer ended 1.6-2.4 m beside the line, outside the line connection's
corridor, and the worst start still took 1529 expansions (measured)."""
LOOK = 6.0
"""The forward pursuit's look-ahead along the line [m]: long, so the car turns onto the line gently and the trailer,
which cuts inside the car's path, is not swung out."""
PULL_AFTER = 300
"""The connection is tried only once a search has expanded this many nodes: a pull-out is a detour of twice the
pull, so where the search finds its way in reverse soon it should (tried from the first expansion on, the median
plan with both gears on the perpendicular grid of bench/planner.py grew from 21.4 to 26.3 m; from the 300th on it
stays 21.4 m, and the worst start there takes 302 expansions instead of 858; measured with the search alone)."""
PULL_TRIES = 40
"""At most this many are tried per search (each about 10 ms): where the first dozens from the bay's depth fail,
the rest mostly fail too, and on a 3.5 m trailer facing away from the bay unlimited tries took one search past its
10 s budget (measured)."""
PULL_GRACE = 600
"""Expansions a pull-out found is held back at most while the search looks for a cheaper way in
(:class:`PullTries`): the search alone found the shorter plans of the perpendicular grid's and the aisle's hard
starts 90-560 expansions after the first pull-out (measured)."""
PULL_HOLD_UNTIL = 1000
"""Nor past this expansion: held from the 780th, ``three_point``'s worst start took 1.2 s with the whole grace, and
a start facing away from the bay is to plan within 1 s (measured, bench/planner.py's grid)."""
BEHIND, AHEAD = 1.0, 3.0
"""Tried from trailer axles at most this far past the goal along its line and at most this far before it [m] (and
within the line connection's lateral and heading corridor): where the trailer has reached the bay's depth."""


class PullTries:
    """How many pull-out connections one search may still try (:data:`PULL_TRIES`), and the cheapest one found,
    held back while the search looks on for a cheaper way in (local to that search).

    A pull-out found at the 300th expansion was often twice as long as what the search alone found a few hundred
    expansions later (the aisle's starts: 28.6-34.6 m against 16.5-20.9 m, measured), so it is returned only once
    :data:`PULL_GRACE` expansions have passed (at the latest at the :data:`PULL_HOLD_UNTIL`-th) or the search ends,
    unless the search finds a cheaper path first. Paths are compared by :func:`connection_cost` from the start:
    the search's own cost-to-come also prices the steering and the proximity of obstacles, which a connection's
    samples do not carry, and that bias kept the pull-outs in a narrow bay (measured).
    """

    def __init__(self, limit: int = PULL_TRIES, grace: int = PULL_GRACE, until: int = PULL_HOLD_UNTIL) -> None:
        self.left, self.grace, self.until = limit, grace, until
        self.held: Path | None = None
        self.cost, self.since = math.inf, 0

    def take(self) -> bool:
        """Use up one try; False when none is left or one is held (while one is held, the search's time goes to
        the search: a try costs about ten expansions, and trying on doubled the worst start's time, measured)."""
        if self.left <= 0 or self.held is not None:
            return False
        self.left -= 1
        return True

    def hold(self, path: Path, cost: float, expansions: int) -> None:
        """Keep ``path`` of ``cost`` (:func:`connection_cost` from the start), found at the ``expansions``-th, if it
        is the cheapest so far. (A search offers one at most: none is tried while one is held.)"""
        if cost < self.cost:
            self.since = expansions if self.held is None else self.since
            self.held, self.cost = path, cost

    def cheaper(self, path: Path, cost: float) -> Path:
        """``path`` of ``cost``, or the held one where that is cheaper."""
        return self.held if self.held is not None and self.cost < cost else path

    def due(self, priority: float, expansions: int) -> Path | None:
        """The held path once its grace is up, or when the search is over (``priority`` ``inf``); else None."""
        if self.held is None or (priority < math.inf and expansions - self.since < self.grace
                                 and expansions < self.until):
            return None
        return self.held


def connection_cost(u: np.ndarray, dt: float, gear: int, forward_penalty: float, gear_change_penalty: float) -> float:
    """The travel and gear changes of inputs ``u[S, 2]`` held ``dt`` each, from a node in ``gear`` (0: the start),
    priced as the search prices them (:func:`~stack.planning.cost.branch_cost` without its steering and proximity
    terms)."""
    v = np.asarray(u, dtype=float)[:, 0]
    moving = np.sign(v[v != 0.0])
    travel = float(np.sum(np.abs(v) * np.where(v > 0.0, forward_penalty, 1.0)) * dt)
    gears = np.concatenate(([gear], moving)) if gear != 0 else moving
    return travel + gear_change_penalty * float(np.count_nonzero(np.diff(gears)))


def pull_due(tx: float, ty: float, yaw: float, goal: tuple[float, float, float]) -> bool:
    """Whether a node with its trailer axle at ``(tx, ty)`` and yaw ``yaw`` is deep enough in the goal's corridor
    for a pull-out connection (:data:`BEHIND`, :data:`AHEAD`, the line connection's lateral and heading bounds)."""
    remaining, lateral = line_coordinates(tx, ty, goal)
    yaw_error = abs((yaw - goal[2] + math.pi) % (2.0 * math.pi) - math.pi)
    return -BEHIND <= remaining <= AHEAD and abs(lateral) <= LATERAL and yaw_error <= YAW


def pull_rollout(x0: np.ndarray, goal: tuple[float, float, float], speed: float, dt: float, steps: int,
                 p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Forward from ``x0`` with the car's rear axle pursuing the goal's line (:data:`LOOK` ahead of its foot point,
    in the goal's heading), its front steer clipped to the limit: ``(x[1, S + 1, 4], u[1, S, 2], feasible[1])``."""
    gx, gy, gyaw = goal
    c, s = math.cos(gyaw), math.sin(gyaw)

    def command(k: int, x: np.ndarray):
        along = (x[:, 0] - gx) * c + (x[:, 1] - gy) * s + LOOK
        dx, dy = gx + along * c - x[:, 0], gy + along * s - x[:, 1]
        alpha = np.arctan2(dy, dx) - x[:, 2]
        steer = np.arctan2(2.0 * p.wheelbase * np.sin(alpha), np.hypot(dx, dy))
        # Never "infeasible": a pursuit that asks for more than the limit just steers at it (drive clips).
        return np.column_stack((np.full(len(x), speed), steer)), np.zeros(len(x), dtype=bool)

    return drive(x0, 1, steps, dt, command, p)


def pull_shot(x0: np.ndarray, goal: Goal, speed: float, dt: float, safety: SafetyChecker, p: VehicleParams,
              kernel: LineKernel | None = None, tries: PullTries | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Pull forward from ``x0``, then reverse onto the goal's line to the goal: ``(x[S+1, 4], u[S, 2])`` or None.

    Tried only from the corridor of :func:`pull_due`, and while ``tries`` has one left (each try from the corridor
    uses one up). One forward rollout to the longest pull; each pull's prefix
    must pass the safety checks, and the line connection from its end must reach the goal
    (:func:`~stack.planning.line_shot.line_shot`).
    """
    target = (goal.x, goal.y, goal.yaw)
    tx, ty = trailer_axle_xy(*np.asarray(x0, dtype=float).tolist(), p, math)
    if not pull_due(tx, ty, float(x0[3]), target) or (tries is not None and not tries.take()):
        return None
    ends = [int(math.ceil(d / (speed * dt))) for d in PULLS]
    xs, us, _ = pull_rollout(x0, target, speed, dt, ends[-1], p)
    for n in ends:
        ok, _ = safety.screen(xs[:, : n + 1])
        if not ok[0]:
            return None  # a longer pull drives the same samples first
        back = line_shot(xs[0, n], goal, speed, dt, safety, p, kernel)
        if back is not None:
            return np.concatenate((xs[0, : n + 1], back[0][1:])), np.concatenate((us[0, :n], back[1]))
    return None
