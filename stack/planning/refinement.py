"""Trajectory refinement: one optimal control problem over the whole manoeuvre, warm-started from the search path.

The Hybrid A* path is kinematically consistent but not drivable as it stands: its front steer jumps where the
primitives change, far faster than the actuator turns, and it keeps only the search's small safety margin. The
refinement solves for the trajectory the rig can drive, on the one rig model (:mod:`stack.core.rig`) at the
control period: the steer is a state whose command ramps within each period under the actuator's angle and
rate limits, exactly as the plant applies it, so replaying the refined inputs reproduces the refined states.

- Constraints: steer angle and rate, speed (its sign per stage as the search drove it, so gear changes stay
  where the search put them and the speed passes through zero there), the planner's hitch bound, each body's
  exact clearance (a soft margin priced per metre, and a hard floor), the trailer's goal pose
  within the refinement's tolerance at the end, and rest at the end.
- Objective: steering rate and acceleration (smoothness), the speed held near the search's (progress, so the
  duration stays the search's rather than growing to buy smoothness), a weak pull towards the search path (it
  keeps the solution in the search's homotopy class), and the clearance margin.

The map enters as each body's exact clearance terms (:mod:`stack.optim.exact_clearance`: its corners on affine
models of their nearest obstacles, and its distance to its nearest obstacle vertices), parameters of a problem
built, and compiled, once per shape (:mod:`stack.planning.refinement_problem`). IPOPT starts from the search
path; the terms are found again at its solution and the problem solved again while they promised more clearance
than the footprints have there. Whatever IPOPT returns is accepted only when a re-simulation of its
inputs through the plant's integration stays within ``replay_tolerance`` of its states (the replayed states
are the plan), keeps the exact footprints clear of the map, respects the hitch bound and ends in the goal;
otherwise the search path is kept and the reason is returned.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np

from stack.core.config import Goal, RefineConfig
from stack.core.footprint import body_polygons
from stack.core.goal import goal_errors
from stack.core.map_context import MapContext
from stack.core.plan import Plan, RefineStats, gears_of
from stack.core.rig import steer_after
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import rig_values
from stack.optim.exact_clearance import ExactTerms, StageTerms
from stack.planning.refinement_problem import Built, Problem, RefinementSolvers, Shape, bucketed, row_bounds

INF = np.inf
_SOLVED = ("Solve_Succeeded", "Solved_To_Acceptable_Level")


def stage_margins(x_ref: np.ndarray, world: MapContext, vehicle: VehicleParams, cfg: RefineConfig) -> np.ndarray:
    """``[N, 2]`` per stage and body: the clearance margin asked for, pursued where there is room, relaxed where
    there is none.

    ``cfg.clearance_margin`` where the search path's exact footprints already have that much; elsewhere what they
    have there plus ``cfg.margin_gain`` (never below the hard floor). Asking a narrow bay for more room than it
    has on both sides at once made IPOPT zigzag between the walls to its iteration cap (measured on a 2.6 m bay).
    """
    have = world.checker.polygon_clearance(body_polygons(x_ref[1:], vehicle))
    return np.clip(have + cfg.margin_gain, cfg.clearance_floor, cfg.clearance_margin)


def _reference(search: Plan, extra: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per stage: the search's states ``[N + 1, 4]``, speeds ``[N]`` and gears ``[N]``, ``extra`` rest stages added."""
    x = np.concatenate((search.x, np.repeat(search.x[-1:], extra, axis=0)))
    v = np.concatenate((search.u[:-1, 0], np.zeros(extra)))
    gear = np.sign(v).astype(int)
    return x, v, gear


def _bounds(vehicle: VehicleParams, start: np.ndarray, gear: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Variable bounds: the start fixed (its steer free), steer within its limit, speed signed by gear."""
    veh, n = vehicle, len(gear)
    z_lo = np.tile([-INF] * 4 + [-veh.max_steer], (n + 1, 1))
    z_hi = np.tile([INF] * 4 + [veh.max_steer], (n + 1, 1))
    z_lo[0, :4] = z_hi[0, :4] = start
    u_lo = np.column_stack((np.where(gear < 0, -veh.max_speed, 0.0), np.full(n, -veh.max_steer_rate)))
    u_hi = np.column_stack((np.where(gear > 0, veh.max_speed, 0.0), np.full(n, veh.max_steer_rate)))
    return (np.concatenate((z_lo.ravel(), u_lo.ravel(), np.zeros(2 * n))),
            np.concatenate((z_hi.ravel(), u_hi.ravel(), np.full(2 * n, INF))))


def _goal_tolerance(cfg: RefineConfig, goal: Goal) -> tuple[float, float]:
    """Where the refined plan must end: the refinement's tolerance, or the scenario's where that is tighter."""
    return min(cfg.goal_position, goal.tolerance.position), min(cfg.goal_yaw, goal.tolerance.yaw)


def _warm_start(built: Built, x_ref: np.ndarray, v_ref: np.ndarray, search: Plan) -> np.ndarray:
    """The search path with its inputs: states as planned, steer commands ramped within the rate limit."""
    problem, veh, dt, n = built.problem, built.vehicle, built.dt, built.problem.n
    wheel = np.concatenate((search.u[:-1, 1], np.full(n - len(search.u) + 1, search.u[-1, 1])))
    steer = np.empty(n + 1)
    steer[0] = np.clip(wheel[0], -veh.max_steer, veh.max_steer)
    for k in range(n):
        steer[k + 1] = steer_after(steer[k], wheel[k], dt, veh)
    return problem.pack(np.column_stack((x_ref, steer)), np.column_stack((v_ref, np.diff(steer) / dt)))


def shortfall(terms: ExactTerms, x: np.ndarray, found: StageTerms, margin: np.ndarray) -> float:
    """How far the clearance rows at ``x`` fall short of what the terms ``found`` elsewhere promised there, up to
    ``margin`` (beyond the margin a wrong promise changes nothing) [m]."""
    promised = np.minimum(terms.rows(x, found), margin)
    return float(np.max(promised - terms.at(x).rows))


MIN_LEG = 0.05
"""A leg of the refined plan along which the car's rear axle travels less than this [m] is dropped (driven at
zero speed): the search's small shunts that the refinement found it did not need shrink to nothing but keep
their gear, and a tracker would be asked to stop and turn back twice for a millimetre."""


def _vanishing_legs(speed: np.ndarray, dt: float) -> np.ndarray:
    """``[N]`` True on the stages of legs (runs of one sign between rests) whose travel is below :data:`MIN_LEG`."""
    gear = gears_of(speed)
    out = np.zeros(len(speed), dtype=bool)
    k = 0
    while k < len(gear):
        if gear[k] == 0:
            k += 1
            continue
        end = k
        while end < len(gear) and gear[end] == gear[k]:
            end += 1
        if np.sum(np.abs(speed[k:end])) * dt < MIN_LEG:
            out[k:end] = True
        k = end
    return out


def _without_vanishing_legs(plan: Plan) -> Plan:
    """``plan`` with its vanishing legs (:data:`MIN_LEG`) commanded at zero speed (its states are then the
    replay's to make, :func:`replayed`)."""
    drop = _vanishing_legs(plan.u[:, 0], plan.dt)
    if not drop.any():
        return plan
    u = plan.u.copy()
    u[drop, 0] = 0.0
    gear = gears_of(u[:, 0])
    for a in (u, gear):
        a.setflags(write=False)
    return dataclasses.replace(plan, u=u, gear=gear)


def _as_plan(w: np.ndarray, problem: Problem, search: Plan, dt: float, stages: int) -> Plan:
    """The first ``stages`` stages of the refined trajectory as a Plan (the rest are the bucket's padding, at
    rest): row k's command ``(v_k, steer_{k+1})`` holds from ``t_k`` to ``t_{k+1}``."""
    z, u = problem.unpack(w)
    x, steer = z[:stages + 1, :4], z[:stages + 1, 4]
    commands = np.column_stack((u[:stages, 0], steer[1:]))
    inputs = np.concatenate((commands, [[0.0, steer[-1]]]))
    gear = gears_of(inputs[:, 0])
    t = dt * np.arange(len(x))
    arrays = (t, x, inputs, gear, steer)
    for a in arrays:
        a.setflags(write=False)
    return Plan(t, x, inputs, gear, search.explored, search.stats, steer=steer)


def replayed(plan: Plan, built: Built) -> tuple[Plan, float]:
    """``plan`` with its states replaced by the plant's replay of its inputs (``built.replay``, limits applied),
    and how far [m, rad] the replay left the states ``plan`` had.

    The solution's states come from the refinement's coarser integration; reversing a trailer is unstable, so
    over a long reverse drive their small differences grow (to centimetres over 40-55 m of reverse loops,
    measured). The replayed states are what the rig does with these inputs, so they are the plan.
    """
    n = built.problem.n
    steps = len(plan.t) - 1
    commands = np.concatenate((plan.u[:steps], np.tile([0.0, plan.steer[-1]], (n - steps, 1))))
    z = np.asarray(built.replay(np.append(plan.x[0], plan.steer[0]), commands.T))[:5, :steps].T
    drift = float(np.abs(z[:, :4] - plan.x[1:]).max())
    x, steer = np.concatenate((plan.x[:1], z[:, :4])), np.concatenate((plan.steer[:1], z[:, 4]))
    for a in (x, steer):
        a.setflags(write=False)
    return dataclasses.replace(plan, x=x, steer=steer), drift


BODIES = ("car", "trailer")


def closest(x: np.ndarray, world: MapContext, vehicle: VehicleParams, dt: float) -> str:
    """Where states ``x[N, 4]`` (stage k at ``k dt``) come closest to the map: the stage, its time and the body."""
    clear = world.checker.polygon_clearance(body_polygons(x, vehicle))  # [N, 2]
    k, body = np.unravel_index(int(np.argmin(clear)), clear.shape)
    return f"the {BODIES[body]} at stage {k} (t = {k * dt:.1f} s), {clear[k, body]:.3f} m from the map"


def check_drivable(plan: Plan, world: MapContext, goal: Goal, vehicle: VehicleParams, built: Built,
                   drift: float = 0.0, hitch_bound: float | None = None) -> str | None:
    """Why ``plan`` (:func:`replayed`, ``drift`` from the solution) is not drivable as it stands (None when it is):
    the replay stays within the refinement's ``replay_tolerance`` of the solution, the exact footprints clear by
    the floor, the hitch within its bound and the end in the goal."""
    cfg = built.problem.shape.cfg
    if drift > cfg.replay_tolerance:
        return f"its inputs do not reproduce its states (drift {drift:.2g})"
    hitch = np.abs(plan.x[:, 2] - plan.x[:, 3]).max()
    if hitch > (built.hitch_bound if hitch_bound is None else hitch_bound) + 1e-6:
        return f"hitch {math.degrees(hitch):.1f} deg beyond the bound"
    floor = cfg.clearance_floor
    clear = float(world.checker.clearance(plan.x).min())
    if clear < floor:
        return f"footprint clearance below the floor {floor:.3f} m: {closest(plan.x, world, vehicle, plan.dt)}"
    pos, yaw = goal_errors(plan.x[-1], goal, vehicle)
    if pos > goal.tolerance.position or yaw > goal.tolerance.yaw:
        return f"ends {pos:.3f} m / {math.degrees(yaw):.2f} deg from the goal"
    return None


def refine(search: Plan, world: MapContext, vehicle: VehicleParams, goal: Goal, cfg: RefineConfig,
           clock: Callable[[], float], solvers: RefinementSolvers | None = None) -> Plan:
    """The drivable plan refined from ``search``, or ``search`` itself with the reason refinement failed.

    The map enters the problem as each body's exact clearance terms. They are found at the search path, and
    found again at the solution and solved again from it while the solution's exact clearance falls short of
    what the terms promised by more than ``cfg.linearisation_tolerance``, at most
    ``cfg.linearisations`` times. ``solvers`` keeps the built solvers for the next plan.
    """
    t0 = clock()
    solvers = solvers if solvers is not None else RefinementSolvers()
    dt = search.dt
    moving = len(search.t) - 1
    extra = int(round(cfg.extra_time / dt))
    n = bucketed(moving + extra)
    x_ref, v_ref, gear = _reference(search, n - moving)
    t_build = clock()
    built = solvers.get(vehicle, dt, Shape(cfg, n))
    build = clock() - t_build
    problem, solver = built.problem, built.solver
    clearance = ExactTerms(world.obstacles, vehicle, problem.shape.counts, cfg.clearance_sharpness)
    margin = stage_margins(x_ref, world, vehicle, cfg)
    lbw, ubw = _bounds(vehicle, x_ref[0], gear)
    # Inside the rig's limit by the margin (the tracker's room), or at the start's hitch where that is beyond it.
    hitch_bound = min(built.hitch_bound, max(built.hitch_bound - cfg.hitch_margin, abs(x_ref[0, 2] - x_ref[0, 3])))
    lbg, ubg = row_bounds(n, hitch_bound, *_goal_tolerance(cfg, goal))
    w = _warm_start(built, x_ref, v_ref, search)
    iterations, status, solved = 0, "not solved", None
    for _ in range(cfg.linearisations):
        terms = clearance.at(problem.unpack(w)[0][1:, :4])
        p = problem.params.pack(rig=rig_values(vehicle), dt=dt, x_ref=x_ref[1:], v_ref=v_ref, margin=margin,
                                corners=terms.corners, points=terms.points, goal=[goal.x, goal.y, goal.yaw])
        sol = solver(x0=w, p=p, lbx=lbw, ubx=ubw, lbg=lbg, ubg=ubg)
        w = np.asarray(sol["x"]).ravel()
        stats = solver.stats()
        status = str(stats.get("return_status", "unknown"))
        iterations += int(stats.get("iter_count", 0))
        if status not in _SOLVED or not np.all(np.isfinite(w)):
            break  # a later solve that fails leaves the last solution that did not (checked below like any)
        solved = w
        if shortfall(clearance, problem.unpack(w)[0][1:, :4], terms, margin) <= cfg.linearisation_tolerance:
            break
    plan = _as_plan(solved, problem, search, dt, moving + extra) if solved is not None else None
    if plan is None:
        where = problem.unpack(w)[0][:, :4]
        reason = f"IPOPT: {status}" if status not in _SOLVED else "non-finite iterate"
        if np.isfinite(where).all():
            reason += f"; its last iterate closest: {closest(where, world, vehicle, dt)}"
    else:
        # How far the plant's integration parts from the solution's, then the plan as the rig will drive it: its
        # vanishing legs dropped, its states replayed (the checks below are on those).
        drift = replayed(plan, built)[1]
        plan = replayed(_without_vanishing_legs(plan), built)[0]
        reason = check_drivable(plan, world, goal, vehicle, built, drift, hitch_bound)
    elapsed = clock() - t0
    if reason is not None:
        return _with_refine(search, RefineStats(False, reason, elapsed, iterations, build))
    return _with_refine(plan, RefineStats(True, "refined", elapsed, iterations, build), search)


def _with_refine(plan: Plan, stats: RefineStats, search: Plan | None = None) -> Plan:
    """``plan`` carrying the refinement's statistics and the search path it came from."""
    return dataclasses.replace(plan, refine=stats, search=search)
