"""Figures of merit computed from results (plans now, closed-loop runs later); plain dicts for JSON."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from stack.core.config import Goal
from stack.core.goal import goal_errors
from stack.core.kinematics import trailer_axle
from stack.core.plan import Plan, PlanStats, cusp_samples
from stack.core.records import GEOMETRY_COLUMNS, RunResult
from stack.core.reference import Reference, legs_driven, tracking_errors
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World

SETTLE_TRAVEL_M = 3.0
"""Trailer travel [m] after which a run counts as settled: the ``*_settled_m`` metrics leave out the ticks before."""

_TICK_BLOCK = 256
"""Ticks per block in :func:`tick_errors` (bounds its ``[ticks, plan samples, 2]`` temporaries)."""


def path_length(xy: np.ndarray) -> float:
    """Length of a polyline ``[N, 2]`` [m]."""
    return float(np.sum(np.hypot(*np.diff(xy, axis=0).T))) if len(xy) > 1 else 0.0


def plan_metrics(plan: Plan, goal: Goal, vehicle: VehicleParams, checker: FootprintChecker) -> dict:
    """The ``plan`` object of metrics.json for a found plan."""
    pos, yaw = goal_errors(plan.x[-1], goal, vehicle)
    hitch = plan.x[:, 2] - plan.x[:, 3]
    return {
        "found": True,
        "algorithm": plan.stats.algorithm,
        "reason": plan.stats.reason,
        "planning_time_s": plan.stats.planning_time_s,
        "expansions": plan.stats.expansions,
        "primitives": plan.stats.generated,
        "duration_s": float(plan.t[-1]),
        "length_m": path_length(trailer_axle(plan.x, vehicle)),
        "gear_changes": len(cusp_samples(plan.gear)),
        "goal_position_error_m": float(pos),
        "goal_yaw_error_deg": math.degrees(float(yaw)),
        "max_abs_hitch_deg": math.degrees(float(np.abs(hitch).max())),
        "max_abs_steer_deg": math.degrees(float(np.abs(plan.u[:, 1]).max())),
        "max_steer_rate_deg_s": math.degrees(max_steer_rate(plan)),
        "min_clearance_m": float(checker.clearance(plan.x).min()),
        **refine_metrics(plan),
    }


def max_steer_rate(plan: Plan) -> float:
    """The fastest steering the plan asks of the actuator [rad/s]: between commands, or of its own steer state."""
    steer = plan.steer if plan.steer is not None else plan.u[:, 1]
    return float(np.abs(np.diff(steer)).max() / plan.dt) if len(steer) > 1 else 0.0


def refine_metrics(plan: Plan) -> dict:
    """Whether the plan is the refined trajectory, why not, and what the refinement cost."""
    r = plan.refine
    if r is None:
        return {"refined": False, "status": plan.refinement_status, "refine_reason": "not asked for"}
    out = {"refined": r.refined, "status": plan.refinement_status, "refine_reason": r.reason, "refine_time_s": r.time_s, "refine_iterations": r.iterations,
           "refine_build_s": r.build_s}
    if plan.search is not None:
        out["search_duration_s"] = float(plan.search.t[-1])
    return out


def failed_plan_metrics(stats: PlanStats) -> dict:
    """The ``plan`` object of metrics.json when no plan was found."""
    return {"found": False, "algorithm": stats.algorithm, "reason": stats.reason,
            "planning_time_s": stats.planning_time_s, "expansions": stats.expansions,
            "primitives": stats.generated}


@dataclass(frozen=True, slots=True)
class PlanSegment:
    """A plan the tracker followed from ``t_start`` until the next segment's start (or the run's end)."""

    t_start: float
    """When the plan was adopted [s] (the initial plan: its first sample time)."""
    t: np.ndarray
    """``[N]`` the plan's sample times on the run's clock [s] (a replan's shifted to when it was adopted)."""
    x: np.ndarray
    """``[N, 4]`` planned states."""
    u: np.ndarray
    """``[N, 2]`` planned inputs."""


ADOPTION_TOLERANCE_S = 1e-9
"""A tick counts as at or after a segment's start when it is at most this much earlier [s] (float round-off)."""


def tick_errors(t: np.ndarray, x: np.ndarray, segments, world: World, believed: VehicleParams, actual: VehicleParams,
                speed: np.ndarray | None = None, stop_speed: float = 0.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per tick of the true states ``x[N, 4]`` at ``t[N]``: cross-track error [m], yaw error [rad], clearance [m].

    As the live loop computes them: piecewise, each tick against the reference of the last
    :class:`PlanSegment` of ``segments`` (ordered by ``t_start``) adopted at or before it, the first segment also
    covering any earlier tick; within a segment, against the leg the delivered rear speeds ``speed[N]`` show the
    rig driving (:func:`stack.core.reference.legs_driven` at ``stop_speed``), or the whole path without them. The references are built from the plans with the ``believed`` rig (the one the
    planner and the tracker use), while the true rig's trailer position and bodies come from the ``actual`` one
    (the plant's, :func:`stack.core.rig.actual_vehicle`).
    """
    x = np.asarray(x, dtype=float).reshape(-1, 4)
    t = np.asarray(t, dtype=float).reshape(-1)
    segments = list(segments)
    if not segments or len(t) != len(x):
        raise ValueError(f"tick_errors needs a plan segment and one time per state ({len(t)} times, {len(x)} states)")
    starts = np.array([s.t_start for s in segments], dtype=float)
    if np.any(np.diff(starts) < 0):
        raise ValueError(f"plan segments out of order: starts {starts.tolist()}")
    which = np.maximum(np.searchsorted(starts, t + ADOPTION_TOLERANCE_S, side="right") - 1, 0)
    checker = FootprintChecker.build(world, actual)
    e_ct, e_yaw, clearance = np.empty(len(x)), np.empty(len(x)), np.empty(len(x))
    for i, seg in enumerate(segments):
        ticks = np.flatnonzero(which == i)
        if len(ticks) == 0:
            continue
        reference = Reference.from_samples(seg.t, seg.x, seg.u, believed)
        legs = None if speed is None else legs_driven(reference, np.asarray(speed, dtype=float)[ticks], stop_speed,
                                                      trailer_axle(x[ticks], actual))
        for j in range(0, len(ticks), _TICK_BLOCK):
            block = slice(j, j + _TICK_BLOCK)
            e_ct[ticks[block]], e_yaw[ticks[block]] = tracking_errors(reference, x[ticks[block]], actual,
                                                                      None if legs is None else legs[block])
    for i in range(0, len(x), _TICK_BLOCK):
        clearance[i:i + _TICK_BLOCK] = checker.clearance(x[i:i + _TICK_BLOCK])
    return e_ct, e_yaw, clearance


def trailer_travel(x: np.ndarray, vehicle: VehicleParams) -> np.ndarray:
    """``[N]`` cumulative path length of the trailer axle over the states ``x[N, 4]``, 0 at the first [m]."""
    if len(x) == 0:
        return np.zeros(0)
    step = np.hypot(*np.diff(trailer_axle(x, vehicle), axis=0).T)
    return np.concatenate(([0.0], np.cumsum(step)))


def settled_cross_track(x: np.ndarray, e_ct: np.ndarray, vehicle: VehicleParams) -> tuple[float, float]:
    """(RMS, max |.|) of the cross-track error over the ticks after :data:`SETTLE_TRAVEL_M` of trailer travel.

    NaN for both (null in JSON) when the trailer never travels that far: a run that short has no settled part.
    """
    settled = e_ct[trailer_travel(x, vehicle) >= SETTLE_TRAVEL_M]
    if len(settled) == 0:
        return math.nan, math.nan
    return float(np.sqrt(np.mean(settled**2))), float(np.max(np.abs(settled)))


def _stats_ms(v: np.ndarray) -> dict:
    if len(v) == 0:
        return {"median": 0.0, "p95": 0.0, "max": 0.0}
    return {"median": float(np.median(v)), "p95": float(np.percentile(v, 95)), "max": float(np.max(v))}


def run_metrics(t: np.ndarray, x: np.ndarray, u_command: np.ndarray, e_ct: np.ndarray, e_yaw: np.ndarray,
                clearance: np.ndarray, solve_ms: np.ndarray, iterations: np.ndarray, failed: np.ndarray,
                outcome: str, goal: Goal, vehicle: VehicleParams) -> dict:
    """Tracking metrics of one run from its per-tick arrays (the one definition; the MCAP exporter uses it too).

    RMS and max are over all ticks, the ``*_settled_m`` ones over the ticks after :data:`SETTLE_TRAVEL_M` of
    trailer travel (NaN when there are none); 'final' is the last tick's true state; control effort is the RMS
    rate of the commanded steer (what the controller asked for: the delivered angle carries the injected
    steering noise, which would give every controller the same floor). ``vehicle`` is the rig the states
    ``x`` are of (the simulated one): the goal errors and the trailer travel use its geometry.
    """
    n = len(t)
    if n == 0:
        return {"ticks": 0, "outcome": outcome}
    pos, yaw = goal_errors(x[-1], goal, vehicle)
    hitch = x[:, 2] - x[:, 3]
    steer_rate = np.diff(u_command[:, 1]) / np.diff(t) if n > 1 else np.zeros(1)
    rms_settled, max_settled = settled_cross_track(x, e_ct, vehicle)
    reached = outcome == "goal" or (outcome == "time_limit" and pos <= goal.tolerance.position
                                    and yaw <= goal.tolerance.yaw)
    return {
        "outcome": outcome,
        "ticks": int(n),
        "duration_s": float(t[-1]),
        "rms_cross_track_m": float(np.sqrt(np.mean(e_ct**2))),
        "max_cross_track_m": float(np.max(np.abs(e_ct))),
        "rms_cross_track_settled_m": rms_settled,
        "max_cross_track_settled_m": max_settled,
        "rms_yaw_error_deg": math.degrees(float(np.sqrt(np.mean(e_yaw**2)))),
        "max_yaw_error_deg": math.degrees(float(np.max(np.abs(e_yaw)))),
        "final_position_error_m": float(pos),
        "final_yaw_error_deg": math.degrees(float(yaw)),
        "final_hitch_deg": math.degrees(float(hitch[-1])),
        "max_abs_hitch_deg": math.degrees(float(np.max(np.abs(hitch)))),
        "min_clearance_m": float(np.min(clearance)),
        "collision": bool(outcome == "collision" or np.min(clearance) < 0.0),
        "jackknife": bool(outcome == "jackknife" or np.max(np.abs(hitch)) > vehicle.max_hitch),
        "reached_goal": bool(reached),
        "control_effort_steer_rate_rms_deg_s": math.degrees(float(np.sqrt(np.mean(steer_rate**2)))),
        "solve_time_ms": _stats_ms(solve_ms[solve_ms > 0]),
        "iterations": _stats_ms(iterations[solve_ms > 0]),
        "solver_failures": int(np.count_nonzero(failed)),
    }


def result_metrics(result: RunResult, goal: Goal, vehicle: VehicleParams) -> dict:
    """:func:`run_metrics` of a finished run, with what it hit and, among moving obstacles, :func:`moving_metrics`."""
    out = run_metrics(result.t, result.x, result.u_command, result.e_ct, result.e_yaw, result.clearance,
                      result.solve_ms, result.iterations, result.failed, result.outcome, goal, vehicle)
    if result.hit:
        out["hit"] = result.hit
    if result.moving_clearance.size and np.isfinite(result.moving_clearance).any():
        out.update(moving_metrics(result))
    if result.stops or (result.safety_clearance.size and np.isfinite(result.safety_clearance).any()):
        out.update(safety_metrics(result))
    return out


def safety_metrics(result: RunResult) -> dict:
    """What the safety layer did in a run it supervised: its stops, why a ``stopped_safe`` run could not go on, and
    the least clearance its sweeps found (of the believed bodies, widened as checked)."""
    swept = result.safety_clearance[np.isfinite(result.safety_clearance)]
    out = {"safety_stops": len(result.stops),
           "stops": [{"t_s": float(s.t), "clearance_m": float(s.clearance), "travel_m": float(s.travel),
                      "reason": s.reason} for s in result.stops],
           "min_swept_clearance_m": float(swept.min()) if swept.size else None}
    if result.stopped_reason:
        out["stopped_reason"] = result.stopped_reason
    return out


def geometry_metrics(result: RunResult, believed: VehicleParams, simulated: VehicleParams,
                     hitch_bias: float = 0.0) -> dict | None:
    """What the observer made of the rig's geometry by the run's end: the lengths believed (the scenario's), as
    estimated with their standard deviations, and as simulated (``hitch_bias``: the simulated sensor's [rad]); None
    when the run had no estimate."""
    rows = result.geometry[np.isfinite(result.geometry).all(axis=1)] if result.geometry.size else result.geometry
    if not len(rows):
        return None
    last = dict(zip(GEOMETRY_COLUMNS, (float(v) for v in rows[-1])))

    def lengths(v: VehicleParams) -> dict:
        return {"hitch_offset_m": float(v.hitch_offset), "trailer_wheelbase_m": float(v.trailer_wheelbase),
                "axle_distance_m": float(v.hitch_offset + v.trailer_wheelbase)}

    return {"believed": lengths(believed),
            "estimated": {"hitch_offset_m": last["hitch_offset"], "trailer_wheelbase_m": last["trailer_wheelbase"],
                          "axle_distance_m": last["hitch_offset"] + last["trailer_wheelbase"],
                          "hitch_bias_deg": math.degrees(last["hitch_bias"])},
            "sigma": {"hitch_offset_m": last["hitch_offset_std"], "trailer_wheelbase_m": last["trailer_wheelbase_std"],
                      "axle_distance_m": last["axle_std"], "hitch_bias_deg": math.degrees(last["hitch_bias_std"])},
            "simulated": {**lengths(simulated), "hitch_bias_deg": math.degrees(hitch_bias)}}


def moving_metrics(result: RunResult) -> dict:
    """Closest approach to any moving obstacle, and how long the controller waited for them."""
    dt = float(np.median(np.diff(result.t))) if len(result.t) > 1 else 0.0
    return {"min_moving_distance_m": float(np.min(result.moving_clearance)),
            "moving_wait_s": float(np.count_nonzero(result.yielding) * dt)}
