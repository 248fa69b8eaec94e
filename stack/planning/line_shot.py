"""Goal connection along the goal's centre line: the trailer reversed onto the line by pure pursuit, its virtual
steer held inside the band the hitch admits, and stopped at the goal.

The Dubins connection (:mod:`~stack.planning.shot`) drives the trailer on arcs and straights whose curvature
jumps; at a hitch outside the band where zero virtual steer is realisable (about 20 deg for the default rig,
16 deg with a 0.9 m hitch offset) no straight is, so a node that has swung its trailer into a bay mouth with
the car still folded across the lane finds no connection, and the search went back to the lane for other
hitch and yaw variants of the same positions (1171 expansions on bay_narrow_lane's worst start, 9394 with a
0.9 m hitch offset; measured with the search alone). Here the trailer follows a feedback law instead of a
fixed curve: pure pursuit of a point ``look`` further along the line, its curvature turned into a virtual
steer and clipped into the node's admissible band at every sample, so the hitch folds back while the trailer
closes on the line. Several look-ahead distances are driven at once; one is accepted when it stops at the
goal within its tolerance, its front steer stayed realisable and the safety checks pass at every sample.

The law is written once over a math namespace (numpy for :func:`line_rollout`, CasADi for :class:`LineKernel`,
which rolls every look-ahead out in one call per chunk of samples, the same numbers).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from stack.core.config import Goal
from stack.core.inverse import admissible_virtual_steer, rear_speed_for_trailer_speed, steer_for_virtual
from stack.core.kinematics import NUMPY_MATH, casadi_math, trailer_axle, trailer_axle_xy
from stack.core.rig import hold_vector
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import rig_from, rig_symbol, rig_values
from stack.optim.buffered import BufferedFunction
from stack.optim.compiled import CodeCache
from stack.planning.primitives import STEER_TOLERANCE, drive, virtual_command
from stack.planning.safety import SafetyChecker

LOOK_AHEADS = (2.0, 3.5, 5.0)
"""Pure-pursuit look-ahead distances [m], one rollout each (short ones close on the line sooner, long ones
swing the car less)."""
REACH = 8.0
"""A connection is tried from trailer axles at most this far before the goal along its line [m]: about a bay's
depth plus a trailer, where the final approach is straight."""
LATERAL = 1.5
"""... and at most this far beside the line [m]."""
YAW = math.radians(40.0)
"""... with the trailer's heading at most this far from the goal's, ..."""
YAW_AT_GOAL, YAW_PER_METRE = math.radians(5.0), math.radians(12.0)
"""... and at most ``YAW_AT_GOAL + YAW_PER_METRE * remaining``: the law turns the trailer only as it travels. Of
2882 connections tried with :data:`YAW` alone on the bench grids (bay_narrow_lane and its variants, the narrow
bays, perpendicular, three_point; the 0.9 m hitch offset and 3.5 m trailer rigs), the 65 that connected needed at
most 5 deg plus 9.1 deg per metre; at 12 deg per metre 1637 are tried, the same 65 connect (measured)."""
CHUNK = 10
"""Samples per CasADi call."""
ARRIVED = 1e-3
"""Remaining distance along the line [m] below which the trailer has reached the goal's foot point (the last
sample's speed is set at its start, so the trailer ends a little short of it, by far less than the tolerance)."""


def line_coordinates(tx, ty, goal: tuple[float, float, float]):
    """``(remaining, lateral)`` of trailer axle ``(tx, ty)`` in the goal's frame: how far before the goal along
    its heading (positive: still to reverse) and how far to its left [m]."""
    gx, gy, gyaw = goal
    c, s = math.cos(gyaw), math.sin(gyaw)
    return (tx - gx) * c + (ty - gy) * s, -(tx - gx) * s + (ty - gy) * c


def line_due(tx: float, ty: float, yaw: float, goal: tuple[float, float, float]) -> bool:
    """Whether a node with its trailer axle at ``(tx, ty)`` and yaw ``yaw`` lies in the corridor before the goal
    where a connection along the line is tried (:data:`REACH`, :data:`LATERAL`, :data:`YAW`,
    :data:`YAW_PER_METRE`)."""
    remaining, lateral = line_coordinates(tx, ty, goal)
    yaw_error = abs((yaw - goal[2] + math.pi) % (2.0 * math.pi) - math.pi)
    return (0.0 < remaining <= REACH and abs(lateral) <= LATERAL
            and yaw_error <= min(YAW, YAW_AT_GOAL + YAW_PER_METRE * remaining))


def pursuit(x, goal, look, speed: float, dt: float, p: VehicleParams, m: Any = NUMPY_MATH):
    """The law at state ``x = (x_r, y_r, psi1, psi2)`` (components first): ``(v_t, delta_t, remaining)``, the
    trailer speed magnitude (``speed``, slower on the last sample so it stops on the goal's foot point, 0
    beyond), the virtual steer (pure pursuit of the point ``look`` [m] further along the line than the trailer's
    foot point, clipped into the band the hitch admits) and the remaining distance along the line.

    ``goal = (x, y, cos yaw, sin yaw)``. Reversing, the trailer's travel heading is ``psi2 + pi``; the point's
    coordinates in that frame give the pursuit curvature ``2 lateral / distance^2``, and the virtual steer of a
    reverse arc of curvature k is ``atan(-k L_T)`` (as in :mod:`~stack.planning.shot`).
    """
    gx, gy, c, s = goal
    tx, ty = trailer_axle_xy(x[0], x[1], x[2], x[3], p, m)
    remaining = (tx - gx) * c + (ty - gy) * s
    ahead = remaining - look
    dx, dy = gx + ahead * c - tx, gy + ahead * s - ty
    cy, sy = m.cos(x[3]), m.sin(x[3])
    forward, lateral = -(dx * cy + dy * sy), dx * sy - dy * cy
    curvature = 2.0 * lateral / (forward * forward + lateral * lateral)
    lo, hi = admissible_virtual_steer(x[2] - x[3], p, m)
    delta_t = m.clip(m.atan(-curvature * p.trailer_wheelbase), lo, hi)
    v_t = m.fmax(0.0, m.fmin(speed, remaining / dt))
    return v_t, delta_t, remaining


def _pursuit_step() -> ca.Function:
    """One sample of :func:`pursuit` driven: ``(x[4], goal[4], look, speed, peak, rig[R], dt) -> (x+, u[2],
    peak+)``, with ``peak`` the largest front steer asked for while moving.

    One Function called on every sample's symbols (CasADi inlines the call in C++): the same expressions built
    sample by sample in Python took most of the kernel's build, which every run pays (measured).
    """
    m = casadi_math()
    x, goal, look, speed, peak = ca.SX.sym("x", 4), ca.SX.sym("goal", 4), ca.SX.sym("look"), ca.SX.sym("speed"), \
        ca.SX.sym("peak")
    rig, dt = rig_symbol(), ca.SX.sym("dt")
    p = rig_from(rig)
    v_t, delta_t, _ = pursuit(ca.vertsplit(x), ca.vertsplit(goal), look, speed, dt, p, m)
    hitch = x[2] - x[3]
    v_r = rear_speed_for_trailer_speed(-v_t, hitch, delta_t, m)
    steer = steer_for_virtual(hitch, delta_t, p, m)
    peak_next = ca.fmax(peak, ca.if_else(v_t > 0.0, ca.fabs(steer), 0.0))
    steer = m.clip(steer, -p.max_steer, p.max_steer)
    return ca.Function("pursuit_step", [x, goal, look, speed, peak, rig, dt],
                       [hold_vector(x, v_r, steer, dt, p, m), ca.vertcat(v_r, steer), peak_next])


@dataclass(frozen=True, slots=True)
class LineKernel:
    """:func:`line_rollout` of ``width`` look-aheads, ``chunk`` samples per CasADi call."""

    function: BufferedFunction
    """``(x0[4, W], goal[4], look[W], speed) -> (x[4, W C], u[2, W C], steer_peak[1, W])``: branch j's
    samples in columns ``j C .. j C + C - 1``."""
    width: int
    """Look-aheads per call W."""
    chunk: int
    """Samples per call C."""
    max_steer: float
    """The front steer limit [rad]."""

    @staticmethod
    def build(p: VehicleParams, dt: float, width: int, chunk: int = CHUNK,
              code: CodeCache | None = None) -> "LineKernel":
        """The kernel for rig ``p`` at sample period ``dt``, on generated C from ``code`` when given."""
        x0, goal, look, speed = ca.SX.sym("x0", 4, width), ca.SX.sym("goal", 4), ca.SX.sym("look", width), \
            ca.SX.sym("speed")
        rig, period = rig_symbol(), ca.SX.sym("dt")
        step = _pursuit_step()
        xs, us, peaks = [], [], []
        for j in range(width):
            x, peak = x0[:, j], ca.SX(0.0)
            for _ in range(chunk):
                x, u, peak = step(x, goal, look[j], speed, peak, rig, period)
                xs.append(x)
                us.append(u)
            peaks.append(peak)
        f = ca.Function("line_shot", [x0, goal, look, speed, rig, period],
                        [ca.horzcat(*xs), ca.horzcat(*us), ca.horzcat(*peaks)])
        return LineKernel(BufferedFunction(f if code is None else code.function("search_line_shot", f),
                                           bound=(rig_values(p), dt)), width, chunk, p.max_steer)

    def rollout(self, x0: np.ndarray, goal: tuple[float, float, float], look: np.ndarray, speed: float,
                steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """:func:`line_rollout` on the kernel (``len(look) == width``), whole chunks up to at least ``steps``."""
        w, c = self.width, self.chunk
        chunks = -(-steps // c)
        g = np.array([goal[0], goal[1], math.cos(goal[2]), math.sin(goal[2])])
        xs, us, peak = np.empty((w, chunks * c + 1, 4)), np.empty((w, chunks * c, 2)), np.zeros(w)
        xs[:, 0] = x0
        for i in range(chunks):
            x, u, pk = self.function(np.ascontiguousarray(xs[:, i * c]), g, look, speed)
            xs[:, i * c + 1:(i + 1) * c + 1] = x.reshape(w, c, 4)
            us[:, i * c:(i + 1) * c] = u.reshape(w, c, 2)
            peak = np.maximum(peak, pk)
        return xs, us, peak <= self.max_steer + STEER_TOLERANCE


def line_rollout(x0: np.ndarray, goal: tuple[float, float, float], look: np.ndarray, speed: float, dt: float,
                 steps: int, p: VehicleParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The rig from ``x0`` under :func:`pursuit` of each look-ahead ``look[W]`` for ``steps`` samples of ``dt``
    (standing once on the goal's foot point): ``(x[W, S + 1, 4], u[W, S, 2], feasible[W])``."""
    g = (goal[0], goal[1], math.cos(goal[2]), math.sin(goal[2]))

    def command(k: int, x: np.ndarray):
        v_t, delta_t, _ = pursuit(x.T, g, look, speed, dt, p)
        return virtual_command(x, -v_t, delta_t, v_t > 0.0, p)

    return drive(x0, len(look), steps, dt, command, p)


def line_shot(x0: np.ndarray, goal: Goal, speed: float, dt: float, safety: SafetyChecker, p: VehicleParams,
              kernel: LineKernel | None = None) -> tuple[np.ndarray, np.ndarray] | None:
    """Reverse from ``x0`` onto the goal's line and stop at the goal: ``(x[S+1, 4], u[S, 2])`` or None.

    Tried only from the corridor of :func:`line_due`. Of the look-aheads that stop within the goal's tolerance
    with a realisable front steer and pass the safety checks, the one with the most clearance (the screening's
    estimate) is returned.
    """
    target = (goal.x, goal.y, goal.yaw)
    tx, ty = trailer_axle_xy(*np.asarray(x0, dtype=float).tolist(), p, math)
    if not line_due(tx, ty, float(x0[3]), target):
        return None
    remaining, _ = line_coordinates(tx, ty, target)
    # Room for the path to be longer than the line (closing on it from the side) and for the slow last sample.
    steps = int(math.ceil(1.5 * remaining / (speed * dt))) + 5
    look = np.array(LOOK_AHEADS)
    if kernel is not None and kernel.width == len(look):
        xs, us, feasible = kernel.rollout(x0, target, look, speed, steps)
    else:
        xs, us, feasible = line_rollout(x0, target, look, speed, dt, steps, p)
    best, best_clearance = None, -math.inf
    for i in np.nonzero(feasible)[0]:
        axle = trailer_axle(xs[i], p)
        arrived = np.nonzero(line_coordinates(axle[:, 0], axle[:, 1], target)[0] <= ARRIVED)[0]
        if len(arrived) == 0:
            continue
        n = int(arrived[0])
        position = math.hypot(axle[n, 0] - goal.x, axle[n, 1] - goal.y)
        yaw_error = abs((xs[i, n, 3] - goal.yaw + math.pi) % (2.0 * math.pi) - math.pi)
        if position > goal.tolerance.position or yaw_error > goal.tolerance.yaw:
            continue
        ok, clearance = safety.screen(xs[i, None, : n + 1])
        if ok[0] and clearance[0] > best_clearance:
            best, best_clearance = (xs[i, : n + 1], us[i, :n]), float(clearance[0])
    return best
