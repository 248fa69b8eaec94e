"""stack.metrics: control effort from the commanded steer, settled cross-track figures, per-tick errors recomputed."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stack.core.config import Goal, ModelError
from stack.core.kinematics import trailer_axle
from stack.core.records import RunResult
from stack.core.reference import Reference, tracking_errors
from stack.core.rig import actual_vehicle, hold
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.metrics import SETTLE_TRAVEL_M, PlanSegment, path_length, result_metrics, tick_errors, trailer_travel
from stack.sinks.files import json_ready

P = VehicleParams()
DT = 0.1


def straight(ticks: int, step: float) -> np.ndarray:
    """States reversing along -x at ``step`` metres per tick, hitch straight."""
    x = np.zeros((ticks, 4))
    x[:, 0], x[:, 1] = 10.0 - step * np.arange(ticks), 5.0
    return x


def result(x: np.ndarray, e_ct: np.ndarray | None = None, u_command: np.ndarray | None = None,
           u_applied: np.ndarray | None = None) -> RunResult:
    n = len(x)
    u_command = np.column_stack((-np.ones(n), 0.2 * np.sin(np.arange(n) / 5.0))) if u_command is None else u_command
    return RunResult(run="closed_loop", t=DT * np.arange(n), x=x, x_measured=x, u_command=u_command,
                     u_applied=u_command.copy() if u_applied is None else u_applied,
                     e_ct=np.zeros(n) if e_ct is None else e_ct, e_yaw=np.zeros(n), clearance=np.ones(n),
                     solve_ms=np.zeros(n), iterations=np.zeros(n, dtype=int), failed=np.zeros(n, dtype=bool),
                     outcome="time_limit")


def metrics(res: RunResult) -> dict:
    return result_metrics(res, Goal(x=0.0, y=5.0), P)


def test_control_effort_is_the_rms_rate_of_the_commanded_steer():
    res = result(straight(50, 0.1))
    want = math.degrees(float(np.sqrt(np.mean((np.diff(res.u_command[:, 1]) / DT) ** 2))))
    assert math.isclose(metrics(res)["control_effort_steer_rate_rms_deg_s"], want, rel_tol=1e-12)


def test_noise_on_the_applied_steer_leaves_the_control_effort_alone():
    res = result(straight(50, 0.1))
    noisy = res.u_command.copy()
    noisy[:, 1] += math.radians(1.5) + np.random.default_rng(0).normal(0.0, math.radians(0.2), len(noisy))
    base, with_noise = metrics(res), metrics(result(res.x, u_command=res.u_command, u_applied=noisy))
    assert with_noise["control_effort_steer_rate_rms_deg_s"] == base["control_effort_steer_rate_rms_deg_s"]


def test_a_change_of_the_commanded_steer_changes_the_control_effort():
    res = result(straight(50, 0.1))
    command = res.u_command.copy()
    command[::2, 1] += math.radians(2.0)  # a chattering command
    changed = metrics(result(res.x, u_command=command, u_applied=res.u_applied))["control_effort_steer_rate_rms_deg_s"]
    assert changed > metrics(res)["control_effort_steer_rate_rms_deg_s"] + 5.0  # 20 deg/s of chatter on top
    assert math.isclose(changed, math.degrees(float(np.sqrt(np.mean((np.diff(command[:, 1]) / DT) ** 2)))),
                        rel_tol=1e-12)


def test_trailer_travel_is_the_trailer_axles_path_length():
    x = [np.array([8.0, 5.0, 0.0, 0.0])]
    for _ in range(40):
        x.append(hold(x[-1], np.array([-1.0, 0.3]), DT, P))
    x = np.array(x)
    travel = trailer_travel(x, P)
    assert travel[0] == 0.0 and np.all(np.diff(travel) > 0)
    assert math.isclose(travel[-1], path_length(trailer_axle(x, P)), rel_tol=1e-12)
    assert travel[-1] < path_length(x[:, :2])  # the trailer cuts the corner: not the car's path
    assert trailer_travel(x[:0], P).shape == (0,)


def test_settled_cross_track_leaves_out_the_first_metres_of_trailer_travel():
    step = 0.07  # tick 43 is the first at or past 3 m (3.01 m); no tick sits on the boundary
    x = straight(80, step)
    k = np.arange(80)
    e_ct = np.where(k < 43, 0.5, 0.01 * (k % 3) - 0.015)
    m = metrics(result(x, e_ct=e_ct))
    settled = e_ct[43:]
    assert SETTLE_TRAVEL_M == 3.0
    assert math.isclose(m["rms_cross_track_settled_m"], float(np.sqrt(np.mean(settled**2))), rel_tol=1e-12)
    assert math.isclose(m["max_cross_track_settled_m"], 0.015, rel_tol=1e-12)
    assert m["max_cross_track_m"] == 0.5  # the whole-run figures keep every tick
    assert math.isclose(m["rms_cross_track_m"], float(np.sqrt(np.mean(e_ct**2))), rel_tol=1e-12)
    keys = list(m)
    assert keys.index("rms_cross_track_settled_m") == keys.index("max_cross_track_m") + 1


def test_settled_cross_track_is_null_when_the_trailer_never_travels_three_metres():
    m = metrics(result(straight(20, 0.1), e_ct=np.full(20, 0.2)))  # 1.9 m of travel
    assert math.isnan(m["rms_cross_track_settled_m"]) and math.isnan(m["max_cross_track_settled_m"])
    as_json = json.loads(json.dumps(json_ready(m)))
    assert as_json["rms_cross_track_settled_m"] is None and as_json["max_cross_track_settled_m"] is None
    assert as_json["rms_cross_track_m"] == pytest.approx(0.2)


@pytest.fixture(scope="module")
def rig_with_model_error():
    """A curved plan, true states beside it, and a true rig that differs from the believed one."""
    plan_x = [np.array([8.0, 5.0, 0.0, 0.0])]
    plan_u = np.column_stack((-np.ones(60), 0.25 * np.sin(np.linspace(0.0, np.pi, 60))))
    for u in plan_u[:-1]:
        plan_x.append(hold(plan_x[-1], u, DT, P))
    plan_x = np.array(plan_x)
    rng = np.random.default_rng(1)
    x = plan_x[::2] + np.array([0.0, 0.15, 0.05, -0.03]) + rng.normal(0.0, 0.02, (30, 4))
    world = World.build((-12.0, 0.0, 14.0, 10.0), [[(-6, 0.5), (-2, 0.5), (-2, 2.5), (-6, 2.5)]], resolution=0.2)
    actual = actual_vehicle(P, ModelError(wheelbase=0.05, hitch_offset=0.2, trailer_wheelbase=0.3))
    return DT * np.arange(60), plan_x, plan_u, x, world, actual


def ticks_of(x: np.ndarray) -> np.ndarray:
    return DT * np.arange(len(x))


def one_plan(plan_t, plan_x, plan_u) -> list[PlanSegment]:
    return [PlanSegment(0.0, plan_t, plan_x, plan_u)]


def test_tick_errors_match_the_live_loops_per_tick_computation(rig_with_model_error):
    plan_t, plan_x, plan_u, x, world, actual = rig_with_model_error
    e_ct, e_yaw, clearance = tick_errors(ticks_of(x), x, one_plan(plan_t, plan_x, plan_u), world, P, actual)
    ref = Reference.from_samples(plan_t, plan_x, plan_u, P)  # what stack.loop does each tick
    checker = FootprintChecker.build(world, actual)
    for k, xk in enumerate(x):
        ct, yaw = tracking_errors(ref, xk, actual)
        assert (e_ct[k], e_yaw[k], clearance[k]) == pytest.approx((ct[0], yaw[0], float(checker.clearance(xk))),
                                                                 rel=1e-12, abs=1e-15)


def test_tick_errors_use_the_believed_rig_for_the_reference_and_the_true_rig_for_the_state(rig_with_model_error):
    plan_t, plan_x, plan_u, x, world, actual = rig_with_model_error
    segments = one_plan(plan_t, plan_x, plan_u)
    right = np.array(tick_errors(ticks_of(x), x, segments, world, P, actual))
    for believed, true in ((P, P), (actual, actual), (actual, P)):
        wrong = np.array(tick_errors(ticks_of(x), x, segments, world, believed, true))
        assert np.abs(wrong[0] - right[0]).max() > 0.01  # cross-track differs by centimetres


def test_tick_errors_of_no_ticks_are_empty(rig_with_model_error):
    plan_t, plan_x, plan_u, _, world, actual = rig_with_model_error
    assert all(a.shape == (0,) for a in tick_errors(np.zeros(0), np.zeros((0, 4)), one_plan(plan_t, plan_x, plan_u),
                                                    world, P, actual))


def replan_of(x0: np.ndarray, t0: float, ticks: int = 40) -> PlanSegment:
    """A plan from ``x0`` steering the other way, adopted at ``t0`` (its times shifted to the run's clock)."""
    x, u = [x0], np.column_stack((-np.ones(ticks), -0.3 * np.sin(np.linspace(0.0, np.pi, ticks))))
    for uk in u[:-1]:
        x.append(hold(x[-1], uk, DT, P))
    return PlanSegment(t0, t0 + DT * np.arange(ticks), np.array(x), u)


def test_tick_errors_are_piecewise_over_the_adopted_plans(rig_with_model_error):
    """As the live loop after replans: each tick against the last plan adopted at or before it."""
    plan_t, plan_x, plan_u, x, world, actual = rig_with_model_error
    t = ticks_of(x)
    segments = one_plan(plan_t, plan_x, plan_u) + [replan_of(x[10], t[10]), replan_of(x[20], t[20])]
    e_ct, e_yaw, clearance = tick_errors(t, x, segments, world, P, actual)
    checker = FootprintChecker.build(world, actual)
    for k, xk in enumerate(x):
        seg = segments[0 if k < 10 else 1 if k < 20 else 2]
        ct, yaw = tracking_errors(Reference.from_samples(seg.t, seg.x, seg.u, P), xk, actual)
        assert (e_ct[k], e_yaw[k], clearance[k]) == pytest.approx((ct[0], yaw[0], float(checker.clearance(xk))),
                                                                 rel=1e-12, abs=1e-15)
    single = tick_errors(t, x, segments[:1], world, P, actual)[0]
    np.testing.assert_array_equal(single[:10], e_ct[:10])
    assert np.abs(single[10:] - e_ct[10:]).max() > 0.05


def test_tick_errors_reject_segments_out_of_order_or_missing(rig_with_model_error):
    plan_t, plan_x, plan_u, x, world, actual = rig_with_model_error
    t = ticks_of(x)
    with pytest.raises(ValueError, match="out of order"):
        tick_errors(t, x, [replan_of(x[20], t[20]), replan_of(x[10], t[10])], world, P, actual)
    with pytest.raises(ValueError, match="segment"):
        tick_errors(t, x, [], world, P, actual)
