"""Trajectory refinement: one optimal control problem over the whole manoeuvre, warm-started from the search path.

The Hybrid A* path is kinematically consistent but not drivable as it stands: its front steer jumps where the
primitives change, far faster than the actuator turns, and it keeps only the search's small safety margin. The
refinement solves for the trajectory the rig can drive, on the one rig model (:mod:`stack.core.rig`) at the
control period: the steer is a state whose command ramps within each period under the actuator's angle and
rate limits, exactly as the plant applies it, so replaying the refined inputs reproduces the refined states.

- Constraints: steer angle and rate, speed (its sign per stage as the search drove it, so gear changes stay
  where the search put them and the speed passes through zero there), the planner's hitch bound, each body's
  clearance from the distance field (a soft margin priced per metre, and a hard floor), the trailer's goal pose
  within the refinement's tolerance at the end, and rest at the end.
- Objective: steering rate and acceleration (smoothness), the speed held near the search's (progress, so the
  duration stays the search's rather than growing to buy smoothness), a weak pull towards the search path (it
  keeps the solution in the search's homotopy class), and the clearance margin.

The problem is solved once per plan with IPOPT from the search path. Whatever IPOPT returns is accepted only when
a re-simulation of its inputs through the plant's integration stays on its states, keeps the exact footprints
clear of the map, respects the hitch bound and ends in the goal; otherwise the search path is kept and the
reason is returned.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np

from stack.core.config import Goal, RefineConfig
from stack.core.footprint import DiscCover, disc_cover, hitch_limit
from stack.core.goal import goal_errors
from stack.core.kinematics import casadi_math, trailer_axle_xy
from stack.core.map_context import MapContext
from stack.core.plan import Plan, RefineStats
from stack.core.rig import advance_np, steer_after
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import body_soft_min, disc_gaps, distance_interpolant, stage_model

INF = np.inf


@dataclass(frozen=True)
class _Problem:
    """What the stage declarations read: the rig, the tunables, the warm start as reference and the models."""

    vehicle: VehicleParams
    """The believed rig."""
    cfg: RefineConfig
    """The refinement's tunables."""
    dt: float
    """Stage length: the plan's sampling period, which is the control period [s]."""
    x_ref: np.ndarray
    """``[N + 1, 4]`` the search path's states per stage (the last one held over the extra stages)."""
    v_ref: np.ndarray
    """``[N]`` the search path's speed per stage (0 over the extra stages)."""
    gear: np.ndarray
    """``[N]`` the speed's sign per stage: -1, +1, or 0 where it must be zero."""
    model: ca.Function
    """One period of the rig model (:func:`stack.optim.blocks.stage_model`)."""
    cover: DiscCover
    """Discs covering both bodies for the clearance rows."""
    field: ca.Function
    """The map's distance field as a CasADi interpolant."""
    hitch_limit: float
    """The planner's hitch bound [rad] (computed once: it scans the body geometry)."""
    margin: np.ndarray
    """``[N, 2]`` the soft clearance margin per stage and body [m] (:func:`stage_margins`)."""


def _stage_function(pr: _Problem) -> ca.Function:
    """One stage, mapped over all stages: ``(z, u, z+, s, v_prev, x_ref+, v_ref, margin) -> (gap, rows, r)``.

    ``gap`` the continuity of the rig model, ``rows`` the hitch and per body the soft margin (with its slack
    ``s``) and the hard floor, ``r`` the least-squares residuals.
    """
    veh, cfg, dt, cover = pr.vehicle, pr.cfg, pr.dt, pr.cover
    z, u, zn, s = ca.SX.sym("z", 5), ca.SX.sym("u", 2), ca.SX.sym("zn", 5), ca.SX.sym("s", 2)
    v_prev, x_ref, v_ref = ca.SX.sym("v_prev"), ca.SX.sym("x_ref", 4), ca.SX.sym("v_ref")
    margin = ca.SX.sym("margin", 2)
    cmd = z[4] + dt * u[1]
    gap = zn - ca.vertcat(pr.model(z[:4], z[4], u[0], cmd, 0.0, 1.0), cmd)
    gaps = disc_gaps(zn, cover, veh, 0.0, lambda j, x, y: pr.field(ca.vertcat(x, y)))
    # The discs stand out beyond the body's sides by this much; a disc gap down to minus it keeps the sides clear.
    body = body_soft_min(gaps, cover, ca.DM.zeros(2), cfg.clearance_sharpness) + ca.DM(cover.body_excess(veh))
    rows = ca.vertcat(zn[2] - zn[3], body - margin + s, body - cfg.clearance_floor)
    cm = casadi_math()
    tx, ty = trailer_axle_xy(zn[0], zn[1], zn[2], zn[3], veh, cm)
    rx, ry = trailer_axle_xy(x_ref[0], x_ref[1], x_ref[2], x_ref[3], veh, cm)
    res = ca.vertcat(math.sqrt(cfg.w_steer_rate) * u[1], math.sqrt(cfg.w_accel) * (u[0] - v_prev) / dt,
                     math.sqrt(cfg.w_speed) * (u[0] - v_ref), math.sqrt(cfg.w_path) * (tx - rx),
                     math.sqrt(cfg.w_path) * (ty - ry), math.sqrt(cfg.w_hitch) * (zn[2] - zn[3]),
                     math.sqrt(0.1 * cfg.w_clearance) * s)
    return ca.Function("stage", [z, u, zn, s, v_prev, x_ref, v_ref, margin], [gap, rows, res])


@dataclass(frozen=True, slots=True)
class _Nlp:
    """The built problem: ``w = [vec(Z) vec(U) vec(S)]`` with ``Z[5, N+1]``, ``U[2, N]``, ``S[2, N]``."""

    problem: dict
    lbw: np.ndarray
    ubw: np.ndarray
    lbg: np.ndarray
    ubg: np.ndarray
    n: int

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(z[N + 1, 5], u[N, 2])`` of a solution."""
        n = self.n
        return w[:5 * (n + 1)].reshape(n + 1, 5), w[5 * (n + 1):5 * (n + 1) + 2 * n].reshape(n, 2)

    def pack(self, z: np.ndarray, u: np.ndarray) -> np.ndarray:
        """The vector of ``z[N + 1, 5]``, ``u[N, 2]`` and zero slacks."""
        return np.concatenate((z.ravel(), u.ravel(), np.zeros(2 * self.n)))


def _bounds(pr: _Problem) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: the start fixed (its steer free), steer within its limit, speed signed by gear."""
    veh, n = pr.vehicle, len(pr.v_ref)
    z_lo = np.tile([-INF] * 4 + [-veh.max_steer], (n + 1, 1))
    z_hi = np.tile([INF] * 4 + [veh.max_steer], (n + 1, 1))
    z_lo[0, :4] = z_hi[0, :4] = pr.x_ref[0]
    u_lo = np.column_stack((np.where(pr.gear < 0, -veh.max_speed, 0.0), np.full(n, -veh.max_steer_rate)))
    u_hi = np.column_stack((np.where(pr.gear > 0, veh.max_speed, 0.0), np.full(n, veh.max_steer_rate)))
    return (np.concatenate((z_lo.ravel(), u_lo.ravel(), np.zeros(2 * n))),
            np.concatenate((z_hi.ravel(), u_hi.ravel(), np.full(2 * n, INF))))


def _goal_tolerance(cfg: RefineConfig, goal: Goal) -> tuple[float, float]:
    """Where the refined plan must end: the refinement's tolerance, or the scenario's where that is tighter."""
    return min(cfg.goal_position, goal.tolerance.position), min(cfg.goal_yaw, goal.tolerance.yaw)


def build_refinement(pr: _Problem, goal: Goal) -> _Nlp:
    """The whole-manoeuvre problem from the search path's start (its steer free) to the goal, at rest."""
    n, cfg = len(pr.v_ref), pr.cfg
    w = ca.MX.sym("w", 5 * (n + 1) + 4 * n)
    z = ca.reshape(w[:5 * (n + 1)], 5, n + 1)  # column k = stage k, as _Nlp.pack lays it out
    u = ca.reshape(w[5 * (n + 1):5 * (n + 1) + 2 * n], 2, n)
    s = ca.reshape(w[5 * (n + 1) + 2 * n:], 2, n)
    v_prev = ca.horzcat(ca.MX(1, 1), u[0, :-1])  # the rig starts at rest
    gap, rows, res = _stage_function(pr).map(n)(z[:, :-1], u, z[:, 1:], s, v_prev, ca.DM(pr.x_ref[1:].T),
                                                ca.DM(pr.v_ref[None, :]), ca.DM(pr.margin.T))
    zn = z[:, -1]
    tx, ty = trailer_axle_xy(zn[0], zn[1], zn[2], zn[3], pr.vehicle, casadi_math())
    # The heading error through its sine (a gradient at zero error, where IPOPT ends) and its cosine (which tells a
    # trailer facing the wrong way, and carries tolerances past 90 deg); whole turns do not count.
    heading = zn[3] - goal.yaw
    goal_rows = ca.vertcat((tx - goal.x) ** 2 + (ty - goal.y) ** 2, ca.sin(heading), ca.cos(heading))
    f = 0.5 * ca.sumsqr(res) + cfg.w_clearance * ca.sum1(ca.vec(s))
    g = ca.vertcat(ca.vec(gap), ca.vec(rows), goal_rows)
    lbw, ubw = _bounds(pr)
    row_lo, row_hi = [-pr.hitch_limit, 0.0, 0.0, 0.0, 0.0], [pr.hitch_limit, INF, INF, INF, INF]
    position, yaw = _goal_tolerance(cfg, goal)
    sin_tol, cos_lo = (math.sin(yaw), 0.0) if yaw < 0.5 * math.pi else (INF, math.cos(yaw))
    lbg = np.concatenate((np.zeros(5 * n), np.tile(row_lo, n), [-INF, -sin_tol, cos_lo]))
    ubg = np.concatenate((np.zeros(5 * n), np.tile(row_hi, n), [position ** 2, sin_tol, INF]))
    return _Nlp({"x": w, "f": f, "g": g}, lbw, ubw, lbg, ubg, n)


def stage_margins(x_ref: np.ndarray, world: MapContext, cover: DiscCover, vehicle: VehicleParams,
                  cfg: RefineConfig) -> np.ndarray:
    """``[N, 2]`` per stage and body: the clearance margin asked for, pursued where there is room, relaxed where
    there is none.

    ``cfg.clearance_margin`` where the search path already has that much; elsewhere what the search path has
    there plus ``cfg.margin_gain`` (never below the hard floor). Asking a narrow bay for more room than it has on
    both sides at once made IPOPT zigzag between the walls to its iteration cap (measured on a 2.6 m bay).
    """
    centres = cover.centres(x_ref[1:], vehicle)
    n_car = len(cover.car_offsets)
    gap = world.field.at(centres) - cover.radii + cover.side_offsets(vehicle)
    have = np.stack((gap[:, :n_car].min(axis=1), gap[:, n_car:].min(axis=1)), axis=1)
    return np.clip(have + cfg.margin_gain, cfg.clearance_floor, cfg.clearance_margin)


def _reference(search: Plan, extra: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per stage: the search's states ``[N + 1, 4]``, speeds ``[N]`` and gears ``[N]``, ``extra`` rest stages added."""
    x = np.concatenate((search.x, np.repeat(search.x[-1:], extra, axis=0)))
    v = np.concatenate((search.u[:-1, 0], np.zeros(extra)))
    gear = np.sign(v).astype(int)
    return x, v, gear


def _warm_start(nlp: _Nlp, pr: _Problem, search: Plan) -> np.ndarray:
    """The search path with its inputs: states as planned, steer commands ramped within the rate limit."""
    veh, dt = pr.vehicle, pr.dt
    n = len(pr.v_ref)
    wheel = np.concatenate((search.u[:-1, 1], np.full(n - len(search.u) + 1, search.u[-1, 1])))
    steer = np.empty(n + 1)
    steer[0] = np.clip(wheel[0], -veh.max_steer, veh.max_steer)
    for k in range(n):
        steer[k + 1] = steer_after(steer[k], wheel[k], dt, veh)
    return nlp.pack(np.column_stack((pr.x_ref, steer)), np.column_stack((pr.v_ref, np.diff(steer) / dt)))


def _solve(nlp: _Nlp, w0: np.ndarray, cfg: RefineConfig) -> tuple[np.ndarray, dict]:
    """IPOPT from ``w0``; the iterate and IPOPT's statistics."""
    # Expanded to SX: the map of stages is evaluated about twice as fast as the MX graph (measured).
    opts = {"print_time": False, "error_on_fail": False, "expand": True,
            "ipopt": {"print_level": 0, "sb": "yes", "max_iter": cfg.max_iter, "max_wall_time": cfg.time_budget,
                      "tol": 1e-6,
                      "acceptable_tol": 1e-4, "acceptable_iter": 5, "linear_solver": "mumps",
                      "mu_strategy": "adaptive"}}
    solver = ca.nlpsol("refine", "ipopt", nlp.problem, opts)
    sol = solver(x0=w0, lbx=nlp.lbw, ubx=nlp.ubw, lbg=nlp.lbg, ubg=nlp.ubg)
    return np.asarray(sol["x"]).ravel(), solver.stats()


def _as_plan(w: np.ndarray, nlp: _Nlp, search: Plan, dt: float) -> Plan:
    """The refined trajectory as a Plan: row k's command ``(v_k, steer_{k+1})`` holds from ``t_k`` to ``t_{k+1}``."""
    z, u = nlp.unpack(w)
    x, steer = z[:, :4], z[:, 4]
    commands = np.column_stack((u[:, 0], steer[1:]))
    inputs = np.concatenate((commands, [[0.0, steer[-1]]]))
    speed = inputs[:, 0]
    gear = np.where(np.abs(speed) > 1e-6, np.sign(speed), 0).astype(np.int8)
    t = dt * np.arange(len(x))
    arrays = (t, x, inputs, gear, steer)
    for a in arrays:
        a.setflags(write=False)
    return Plan(t, x, inputs, gear, search.explored, search.stats, steer=steer)


def check_drivable(plan: Plan, world: MapContext, goal: Goal, vehicle: VehicleParams, substeps: int,
                   floor: float, hitch_bound: float) -> str | None:
    """Why ``plan`` is not drivable as it stands (None when it is): replayed through the rig model at the plant's
    step its states must be reproduced, the exact footprints clear by ``floor``, the hitch within its bound and
    the end in the goal."""
    x, steer = plan.x[0], plan.steer[0]
    replay = [x]
    for k in range(len(plan.t) - 1):
        x, steer = advance_np(x, steer, plan.u[k], plan.dt, substeps, vehicle)
        replay.append(x)
    drift = float(np.abs(np.asarray(replay) - plan.x).max())
    if drift > 1e-3:
        return f"its inputs do not reproduce its states (drift {drift:.2g})"
    hitch = np.abs(plan.x[:, 2] - plan.x[:, 3]).max()
    if hitch > hitch_bound + 1e-6:
        return f"hitch {math.degrees(hitch):.1f} deg beyond the bound"
    clear = float(world.checker.clearance(plan.x).min())
    if clear < floor:
        return f"footprint clearance {clear:.3f} m below the floor {floor:.3f} m"
    pos, yaw = goal_errors(plan.x[-1], goal, vehicle)
    if pos > goal.tolerance.position or yaw > goal.tolerance.yaw:
        return f"ends {pos:.3f} m / {math.degrees(yaw):.2f} deg from the goal"
    return None


def refine(search: Plan, world: MapContext, vehicle: VehicleParams, goal: Goal, cfg: RefineConfig,
           clock: Callable[[], float]) -> Plan:
    """The drivable plan refined from ``search``, or ``search`` itself with the reason refinement failed."""
    t0 = clock()
    dt = search.dt
    extra = int(round(cfg.extra_time / dt))
    x_ref, v_ref, gear = _reference(search, extra)
    cover = disc_cover(vehicle, cfg.car_discs, cfg.trailer_discs)
    pr = _Problem(vehicle, cfg, dt, x_ref, v_ref, gear, stage_model(vehicle, dt, cfg.substeps), cover,
                  distance_interpolant(world.field), hitch_limit(vehicle),
                  stage_margins(x_ref, world, cover, vehicle, cfg))
    nlp = build_refinement(pr, goal)
    w, stats = _solve(nlp, _warm_start(nlp, pr, search), cfg)
    status = str(stats.get("return_status", "unknown"))
    iterations = int(stats.get("iter_count", 0))
    plan = _as_plan(w, nlp, search, dt) if np.all(np.isfinite(w)) else None
    reason = f"IPOPT: {status}" if status not in ("Solve_Succeeded", "Solved_To_Acceptable_Level") else None
    if reason is None and plan is not None:
        reason = check_drivable(plan, world, goal, vehicle, cfg.check_substeps, cfg.clearance_floor, pr.hitch_limit)
    elapsed = clock() - t0
    if reason is not None or plan is None:
        return _with_refine(search, RefineStats(False, reason or "non-finite iterate", elapsed, iterations))
    return _with_refine(plan, RefineStats(True, "refined", elapsed, iterations), search)


def _with_refine(plan: Plan, stats: RefineStats, search: Plan | None = None) -> Plan:
    """``plan`` carrying the refinement's statistics and the search path it came from."""
    return dataclasses.replace(plan, refine=stats, search=search)
