"""The refinement's optimal control problem, declared once per shape and solved for any plan of that shape.

Everything that belongs to one plan is a parameter: the rig (:func:`stack.optim.blocks.rig_values`) and the
plan's period, the search path as reference, its speeds, the clearance margins, the exact clearance terms of both
bodies (:mod:`stack.optim.exact_clearance`), and the goal. The start, the gears and the goal tolerance are bounds.
So the problem depends only on the tunables and the number of stages, and its solver is built once for a shape and
reused (:class:`RefinementSolvers`) for every rig: a rig never seen before compiles nothing. Plan lengths are
rounded up to a multiple of :data:`STAGE_BUCKET` stages with rest stages, so a few shapes cover every plan.

Stage state ``z = (x_r, y_r, psi1, psi2, steer)``, ``steer`` the actuator angle; stage input ``u = (v,
steer_rate)``, the command of stage k ``steer_k + dt * steer_rate_k``, ramped to within the period as the plant
applies it. Variables ``w = [vec(Z) vec(U) vec(S)]`` with ``Z[5, N+1]``, ``U[2, N]`` and the clearance slacks
``S[2, N]`` (car, trailer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from stack.core.bounded_cache import BoundedCache
from stack.core.config import RefineConfig
from stack.core.footprint import hitch_limit
from stack.core.kinematics import casadi_math, trailer_axle_xy
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import RIG_SIZE, replay_function, rig_from, rig_symbol, stage_model
from stack.optim.compiled import CodeCache
from stack.optim.exact_clearance import TermCounts, rows_function
from stack.optim.layout import BlockLayout

STAGE_BUCKET = 20
"""Plans are padded with rest stages to a multiple of this many stages, so one solver serves many plans."""


@dataclass(frozen=True, slots=True)
class Shape:
    """What the problem's structure depends on (and its solver is cached by)."""

    cfg: RefineConfig
    """The refinement's tunables."""
    stages: int
    """Number of stages N."""

    @property
    def counts(self) -> TermCounts:
        """The exact clearance terms per body of the clearance rows."""
        return TermCounts(points=self.cfg.clearance_points)


def parameter_layout(stages: int, counts: TermCounts) -> BlockLayout:
    """The parameter vector of one plan (stage-major, stage k = row k, for stages 1..N)."""
    return BlockLayout.of(
        ("rig", (RIG_SIZE,)),  # the believed rig (stack.optim.blocks.rig_values)
        ("dt", ()),  # stage length: the plan's sampling period [s]
        ("x_ref", (stages, 4)),  # the search path's states, the pull's reference
        ("v_ref", (stages,)),  # the search path's speeds (0 on the rest stages)
        ("margin", (stages, 2)),  # the soft clearance margin of each body [m]
        ("corners", (stages, counts.corner_slots, 3)),  # the bodies' corner models (g_x, g_y, a)
        ("points", (stages, counts.point_slots, 2)),  # the bodies' nearest obstacle vertices
        ("goal", (3,)),  # the trailer axle's goal (x, y, yaw)
    )


def _stage_function(shape: Shape) -> ca.Function:
    """One stage, mapped over all stages: ``(z, u, z+, s, v_prev, x_ref+, v_ref, margin, corners, points, rig, dt)
    -> (gap, rows, r)``: the rig model's continuity, the hitch and per body the soft margin (with its slack ``s``)
    and the hard floor, and the least-squares residuals."""
    cfg, counts = shape.cfg, shape.counts
    rig, dt = rig_symbol(), ca.SX.sym("dt")
    veh = rig_from(rig)
    model = stage_model(None, cfg.substeps)
    z, u, zn, s = ca.SX.sym("z", 5), ca.SX.sym("u", 2), ca.SX.sym("zn", 5), ca.SX.sym("s", 2)
    v_prev, x_ref, v_ref = ca.SX.sym("v_prev"), ca.SX.sym("x_ref", 4), ca.SX.sym("v_ref")
    margin = ca.SX.sym("margin", 2)
    corners = ca.SX.sym("corners", 3 * counts.corner_slots)
    points = ca.SX.sym("points", 2 * counts.point_slots)
    cmd = z[4] + dt * u[1]
    gap = zn - ca.vertcat(model(z[:4], z[4], u[0], cmd, 0.0, 1.0, rig, dt), cmd)
    body = rows_function(counts, cfg.clearance_sharpness)(
        zn[:4], ca.reshape(corners, 3, counts.corner_slots), ca.reshape(points, 2, counts.point_slots), rig)
    rows = ca.vertcat(zn[2] - zn[3], body - margin + s, body - cfg.clearance_floor)
    cm = casadi_math()
    tx, ty = trailer_axle_xy(zn[0], zn[1], zn[2], zn[3], veh, cm)
    rx, ry = trailer_axle_xy(x_ref[0], x_ref[1], x_ref[2], x_ref[3], veh, cm)
    res = ca.vertcat(math.sqrt(cfg.w_steer_rate) * u[1], math.sqrt(cfg.w_accel) * (u[0] - v_prev) / dt,
                     math.sqrt(cfg.w_speed) * (u[0] - v_ref), math.sqrt(cfg.w_path) * (tx - rx),
                     math.sqrt(cfg.w_path) * (ty - ry), math.sqrt(cfg.w_hitch) * (zn[2] - zn[3]),
                     math.sqrt(0.1 * cfg.w_clearance) * s)
    return ca.Function("stage", [z, u, zn, s, v_prev, x_ref, v_ref, margin, corners, points, rig, dt],
                       [gap, rows, res])


@dataclass(frozen=True, slots=True)
class Problem:
    """The declared problem of one shape: ``min f(w, p)`` s.t. ``g(w, p)`` within its bounds."""

    shape: Shape
    nlp: dict
    """What ``nlpsol`` takes (casadi.MX)."""
    params: BlockLayout
    """The parameter blocks (:func:`parameter_layout`)."""

    @property
    def n(self) -> int:
        """Number of stages."""
        return self.shape.stages

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z[N + 1, 5], u[N, 2])`` of a solution."""
        n = self.n
        return w[:5 * (n + 1)].reshape(n + 1, 5), w[5 * (n + 1):5 * (n + 1) + 2 * n].reshape(n, 2)

    def pack(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The vector of ``z[N + 1, 5]``, ``u[N, 2]`` and zero slacks."""
        return np.concatenate((z.ravel(), u.ravel(), np.zeros(2 * self.n)))


ROWS_PER_STAGE = 5
"""Per stage: the hitch, each body's soft margin, each body's hard floor."""


def declare(shape: Shape) -> Problem:
    """The whole-manoeuvre problem of ``shape`` (its rows' bounds are :func:`row_bounds`)."""
    n, cfg, counts = shape.stages, shape.cfg, shape.counts
    params = parameter_layout(n, counts)
    p = ca.MX.sym("p", params.size)
    w = ca.MX.sym("w", 5 * (n + 1) + 4 * n)
    z = ca.reshape(w[:5 * (n + 1)], 5, n + 1)  # column k = stage k, as Problem.pack lays it out
    u = ca.reshape(w[5 * (n + 1):5 * (n + 1) + 2 * n], 2, n)
    s = ca.reshape(w[5 * (n + 1) + 2 * n:], 2, n)
    v_prev = ca.horzcat(ca.MX(1, 1), u[0, :-1])  # the rig starts at rest

    def stage_block(name: str, rows: int):
        return ca.reshape(p[params[name].slice], rows, n)

    gap, rows, res = _stage_function(shape).map(n, "serial")(
        z[:, :-1], u, z[:, 1:], s, v_prev, stage_block("x_ref", 4), stage_block("v_ref", 1),
        stage_block("margin", 2), stage_block("corners", 3 * counts.corner_slots),
        stage_block("points", 2 * counts.point_slots), p[params["rig"].slice], p[params["dt"].slice])
    zn, goal = z[:, -1], p[params["goal"].slice]
    tx, ty = trailer_axle_xy(zn[0], zn[1], zn[2], zn[3], rig_from(p[params["rig"].slice]), casadi_math())
    # The heading error through its sine (a gradient at zero error, where IPOPT ends) and its cosine (which tells a
    # trailer facing the wrong way, and carries tolerances past 90 deg); whole turns do not count.
    heading = zn[3] - goal[2]
    goal_rows = ca.vertcat((tx - goal[0]) ** 2 + (ty - goal[1]) ** 2, ca.sin(heading), ca.cos(heading))
    f = 0.5 * ca.sumsqr(res) + cfg.w_clearance * ca.sum1(ca.vec(s))
    g = ca.vertcat(ca.vec(gap), ca.vec(rows), goal_rows)
    return Problem(shape, {"x": w, "p": p, "f": f, "g": g}, params)


def row_bounds(n: int, hitch_bound: float, position: float, yaw: float) -> tuple[np.ndarray, np.ndarray]:
    """``(lbg, ubg)``: continuity, per stage the hitch within ``hitch_bound`` and the clearance rows non-negative,
    and the end within ``position`` and ``yaw`` of the goal."""
    inf = np.inf
    row_lo, row_hi = [-hitch_bound, 0.0, 0.0, 0.0, 0.0], [hitch_bound, inf, inf, inf, inf]
    sin_tol, cos_lo = (math.sin(yaw), 0.0) if yaw < 0.5 * math.pi else (inf, math.cos(yaw))
    lbg = np.concatenate((np.zeros(5 * n), np.tile(row_lo, n), [-inf, -sin_tol, cos_lo]))
    ubg = np.concatenate((np.zeros(5 * n), np.tile(row_hi, n), [position ** 2, sin_tol, inf]))
    return lbg, ubg


def _ipopt_options(cfg: RefineConfig) -> dict:
    # Interpreted, it runs expanded to SX: the map of stages is evaluated about twice as fast as the MX graph
    # (measured); compiled, the generated code is faster still (0.15 s against 0.21 s per plan, measured).
    return {"print_time": False, "error_on_fail": False,
            "ipopt": {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter, "max_wall_time": cfg.time_budget,
                      "tol": 1e-6, "acceptable_tol": 1e-4, "acceptable_iter": 5, "linear_solver": "mumps",
                      "mu_strategy": "adaptive"}}


@dataclass(frozen=True, slots=True)
class Built:
    """Everything of one rig, period and shape that is built once: the problem, its solver (the shape's, shared by
    every rig), and what checks a solution."""

    problem: Problem
    solver: ca.Function
    """IPOPT on ``problem``."""
    vehicle: VehicleParams
    """The believed rig."""
    dt: float
    """Stage length: the plan's sampling period [s]."""
    hitch_bound: float
    """The planner's hitch bound [rad] (it scans the body geometry)."""
    replay: ca.Function
    """The plant's replay of the N commands at ``cfg.check_substeps`` (:func:`stack.optim.blocks.replay_function`)."""


@dataclass(slots=True)
class RefinementSolvers:
    """The refinement's solvers, built on first use per :class:`Shape` and kept for the next plan, of any rig.

    One is owned by whoever plans repeatedly (a run and its replans, a benchmark): building a solver costs
    about a second, solving a plan a fraction of that.
    """

    code: CodeCache = field(default_factory=CodeCache.default)
    """Where the compiled problems are kept (:class:`stack.optim.compiled.CodeCache`)."""
    _solvers: BoundedCache = field(default_factory=lambda: BoundedCache(8))
    _built: BoundedCache = field(default_factory=lambda: BoundedCache(8))

    def get(self, vehicle: VehicleParams, dt: float, shape: Shape) -> Built:
        """What is built for rig ``vehicle`` at period ``dt`` and ``shape`` (the least recently used of more than
        eight is dropped)."""
        return self._built.get((vehicle, dt, shape), lambda: self._build(vehicle, dt, shape))

    def _build(self, vehicle: VehicleParams, dt: float, shape: Shape) -> Built:
        problem, solver = self._solvers.get(shape, lambda: self._solver(shape))
        return Built(problem, solver, vehicle, dt, hitch_limit(vehicle),
                     replay_function(vehicle, dt, shape.cfg.check_substeps, shape.stages))

    def _solver(self, shape: Shape) -> tuple[Problem, ca.Function]:
        problem = declare(shape)
        return problem, self.code.nlpsol("refine", "ipopt", problem.nlp, _ipopt_options(shape.cfg))


def bucketed(stages: int) -> int:
    """The number of stages of the solver a plan of ``stages`` stages uses."""
    return STAGE_BUCKET * math.ceil(stages / STAGE_BUCKET)
