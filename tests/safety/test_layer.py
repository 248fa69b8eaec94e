"""The safety layer in the loop: it stops a rig driven at a wall before contact, with the speed ramped; it slows
before it stops, lets a rig drive away from what it stands near, widens the trailer by the geometry's
uncertainty, and a stop that no plan goes on from ends the run stopped_safe."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stack.control import OpenLoopReplay
from stack.control.demo import straight_reverse
from stack.core.config import DisturbanceConfig, Goal, GoalTolerance, ReplanConfig, SafetyConfig, SensorsConfig, SimConfig
from stack.core.kinematics import state_from_trailer
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.loop import LoopSetup, Replanning, run
from stack.metrics import result_metrics
from stack.core.footprint import body_polygons
from stack.safety import SafetyLayer
from stack.safety.layer import point_speed, widened
from stack.safety.sweep import SPACING, speed_within, stopping_distance
from stack.sim.disturbances import realise
from stack.sim.plant import Plant
from stack.sinks.memory import MemorySink

P = VehicleParams()
NONE = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                         process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                         initial_yaw_offset=0.0)
REF = straight_reverse(P, duration=5.0)  # trailer axle from (0, 0) to (-5, 0), heading +x, in reverse
GOAL = Goal(x=-5.0, y=0.0, yaw=0.0, tolerance=GoalTolerance(position=0.05, yaw=math.radians(1.0)))
WALL_X = -4.5
"""The wall's face: the trailer's rear face (1 m behind its axle) reaches it with the axle at -3.5 m, short of the
plan's end."""
CFG = SafetyConfig()


def world(wall_x: float = WALL_X) -> World:
    return World.build((-20.0, -10.0, 10.0, 10.0), [np.array([[wall_x - 1.0, -5.0], [wall_x, -5.0], [wall_x, 5.0],
                                                               [wall_x - 1.0, 5.0]])], 0.1)


def setup(w: World, cfg: DisturbanceConfig = NONE) -> LoopSetup:
    plant = Plant(P, 0.1, 10, FootprintChecker.build(w, P))
    return LoopSetup(REF, plant, realise(cfg, 200, 0.1, np.random.SeedSequence(0), SensorsConfig.exact()), GOAL, SimConfig(settle_time=2.0))


def layer(w: World, cfg: SafetyConfig = CFG) -> SafetyLayer:
    return SafetyLayer(cfg, P, FootprintChecker.build(w, P), 0.1)


def test_without_the_layer_the_replay_drives_into_the_wall():
    res = run("closed_loop", setup(world()), OpenLoopReplay(REF), [])
    assert res.outcome == "collision"


def test_the_layer_stops_the_rig_before_the_wall_with_the_speed_ramped_and_ends_stopped_safe():
    w = world()
    guard = layer(w)
    sink = MemorySink()
    res = run("closed_loop", setup(w), OpenLoopReplay(REF), [sink], safety=guard)
    assert res.outcome == "stopped_safe"
    assert res.clearance.min() > 0.0  # the plant, the referee, saw no contact
    # At the wall, not far before it: the stop clearance, the widening and the reach, and a sample or two.
    assert res.clearance[-1] < CFG.stop_clearance + CFG.length_uncertainty + CFG.reach + 2 * SPACING
    assert len(res.stops) == 1 and "map.obstacles[0]" in res.stops[0].reason and "trailer" in res.stops[0].reason
    assert "does not replan" in res.stopped_reason
    first = int(np.argmax(res.stopping))
    speeds = np.abs(res.u_command[first - 1:, 0])
    # Ramped within the deceleration, never stepped, down to a standstill.
    assert np.all(np.diff(speeds) <= 1e-12) and np.all(-np.diff(speeds) <= CFG.deceleration * 0.1 + 1e-9)
    assert speeds[-1] == 0.0 and speeds[0] > CFG.deceleration * 0.1
    assert [r.k for r in sink.records if r.stop is not None] == [first]
    m = result_metrics(res, GOAL, P)
    assert m["safety_stops"] == 1 and m["stops"][0]["reason"] == res.stops[0].reason
    assert m["stopped_reason"] == res.stopped_reason and not m["collision"]


class _Retargeting(OpenLoopReplay):
    def retarget(self, reference) -> None:
        self._reference = reference


def _forward_from(measured: np.ndarray, seconds: float = 2.0):
    """A stand-in plan: straight ahead at 1 m/s from the measured state (away from a wall behind)."""
    from stack.core.plan import ExploredTree, Plan, PlanStats

    t = np.arange(0.0, seconds + 1e-9, 0.1)
    x = np.array([measured + np.array([s, 0.0, 0.0, 0.0]) for s in t])
    empty = np.zeros((0, 2, 2))
    return Plan(t, x, np.tile([1.0, 0.0], (len(t), 1)), np.ones(len(t), dtype=np.int8),
                ExploredTree(empty, empty, np.zeros(0, dtype=bool)), PlanStats("test", "found", 0, 0, 0.0))


def test_a_stop_the_planner_goes_on_from_is_followed_by_the_new_plan():
    w, calls = world(), []

    def plan_from(measured, avoid=(), vehicle=None):
        calls.append(measured)
        return _forward_from(measured)

    res = run("closed_loop", setup(w), _Retargeting(REF), [],
              replanning=Replanning(ReplanConfig(max_cross_track=5.0), plan_from, P), safety=layer(w))
    assert len(calls) == 1 and len(res.stops) == 1 and res.outcome != "stopped_safe"
    assert res.clearance.min() > 0.0 and res.replan_times[0] > res.stops[0].t
    after = res.t > res.replan_times[0]
    assert res.u_command[after, 0].max() == pytest.approx(1.0)  # driving the new plan, away from the wall
    assert not res.stopping[after].any()


def test_a_planner_that_finds_nothing_ends_the_run_stopped_safe_with_its_reason():
    w = world()
    res = run("closed_loop", setup(w), _Retargeting(REF), [],
              replanning=Replanning(ReplanConfig(), lambda x, avoid=(), vehicle=None: "no_path, 812 expansions", P),
              safety=layer(w))
    assert res.outcome == "stopped_safe" and "no_path, 812 expansions" in res.stopped_reason


def _pose(layer_: SafetyLayer, trailer_x: float, hitch: float = 0.0) -> np.ndarray:
    x = state_from_trailer(trailer_x, 0.0, 0.0, hitch, P)
    layer_.observe(x)
    return x


def test_a_fast_approach_is_slowed_to_a_speed_it_can_stop_from_before_it_is_stopped():
    w = world()
    guard = layer(w)
    # The trailer's rear 0.8 m from the wall: at 1.5 m/s the rig needs 0.15 + 0.75 m and the reach.
    _pose(guard, WALL_X + 1.0 + 0.8)
    guard.sent(np.array([-1.0, 0.0]))
    v = guard.check(0.0, np.array([-1.5, 0.0]), None)
    assert v.limited and v.stop is None
    room = 0.8 - CFG.stop_clearance - CFG.reach - CFG.length_uncertainty
    exact = speed_within(room, 0.1, CFG.deceleration)
    assert exact - 0.06 <= -v.u[0] <= exact  # the sweep's samples are 5 cm apart: never faster than the exact one
    assert stopping_distance(speed_within(0.5, 0.1, 1.5), 0.1, 1.5) == pytest.approx(0.5)


def test_near_the_wall_driving_away_goes_on_and_driving_along_or_towards_it_stops():
    w = world()
    guard = layer(w)
    _pose(guard, WALL_X + 1.0 + CFG.length_uncertainty + 0.01)  # inside the stop clearance (widened)
    assert guard.check(0.0, np.array([0.5, 0.0]), None).stop is None  # forward: away from the wall
    assert guard.check(0.1, np.array([-0.1, 0.0]), None).stop is not None


def test_the_trailer_is_widened_by_the_geometry_uncertainty_an_observer_reports():
    w = world()
    gap = 0.15  # the trailer's believed rear 15 cm from the wall
    sure, unsure = layer(w, dataclasses.replace(CFG, length_uncertainty=0.0)), layer(w)
    for g in (sure, unsure):
        _pose(g, WALL_X + 1.0 + gap)
        g.sent(np.array([-0.3, 0.0]))
    assert sure.check(0.0, np.array([-0.05, 0.0]), None).stop is None  # 15 cm, no doubt: may creep on
    assert unsure.check(0.0, np.array([-0.05, 0.0]), None).stop is not None  # the 10 cm prior: it may be there
    learnt = layer(w)
    _pose(learnt, WALL_X + 1.0 + gap)
    learnt.sent(np.array([-0.3, 0.0]))
    assert learnt.check(0.0, np.array([-0.05, 0.0]), None, length_uncertainty=0.01).stop is None


def test_a_supervised_run_without_obstacles_is_never_touched():
    w = World.build((-20.0, -10.0, 10.0, 10.0), [], 0.1)
    res = run("closed_loop", setup(w), OpenLoopReplay(REF), [], safety=layer(w))
    plain = run("closed_loop", setup(w), OpenLoopReplay(REF), [])
    assert res.outcome == plain.outcome == "goal" and not res.stops and not res.stopping.any()
    np.testing.assert_array_equal(res.u_command, plain.u_command)
    assert np.isfinite(res.safety_clearance).all() and np.isinf(plain.safety_clearance).all()


def test_a_stop_inside_the_goal_region_ends_the_run_at_the_goal_without_a_replan():
    w, calls = world(), []
    wide = Goal(x=-5.0, y=0.0, yaw=0.0, tolerance=GoalTolerance(position=2.0, yaw=math.radians(5.0)))
    s = dataclasses.replace(setup(w), goal=wide)
    res = run("closed_loop", s, _Retargeting(REF), [],
              replanning=Replanning(ReplanConfig(), lambda x, avoid=(), vehicle=None: calls.append(x) or "never asked", P),
              safety=layer(w))
    assert res.outcome == "goal" and len(res.stops) == 1 and not calls and res.stopped_reason == ""
    assert res.t[-1] < REF.duration  # before the plan's end: the wall is short of the planned goal


def test_noisier_measurements_widen_the_bodies_more():
    w = world()
    rng = np.random.default_rng(4)
    margins = {}
    for noise in (0.0, 0.03):
        guard = layer(w)
        x = state_from_trailer(WALL_X + 1.0 + 0.6, 0.0, 0.0, 0.0, P)
        for _ in range(60):  # standing, measured again and again
            pose = guard.observe(x + np.r_[rng.normal(0.0, noise, 2), rng.normal(0.0, noise / 5, 2)])
            guard.sent(np.zeros(2))
        margins[noise] = guard.noise_margins
        clear = guard.check(0.0, np.array([-0.05, 0.0]), None).clearance
        exact = FootprintChecker.build(w, P).polygon_clearance(
            body_polygons(pose, widened(P, CFG.length_uncertainty, 0.0))).min()
        # The sweep's least, or a lower bound of it (when nothing is within reach): never more than at the pose.
        reach = stopping_distance(0.05, 0.1, CFG.deceleration) + CFG.reach
        assert exact - margins[noise].max() - point_speed(P) * reach - 1e-9 <= clear <= exact - margins[noise].min()
    np.testing.assert_array_equal(margins[0.0], 0.0)
    assert margins[0.03].min() > 2 * 0.8 * 0.03 / np.sqrt(5)  # two sigmas of the averaged pose, at least


def test_no_point_of_either_body_moves_faster_than_the_point_speed_bound():
    from stack.core.rig import hold

    rng = np.random.default_rng(5)
    bound = point_speed(P)
    for _ in range(200):
        hitch = rng.uniform(-0.9, 0.9) * P.max_hitch
        x = state_from_trailer(0.0, 0.0, rng.uniform(-3, 3), hitch, P)
        u = np.array([rng.choice([-1.0, 1.0]), rng.uniform(-1, 1) * P.max_steer])
        step = 1e-4
        moved = np.linalg.norm(body_polygons(hold(x, u, step, P), P) - body_polygons(x, P), axis=-1).max()
        assert moved / step <= bound + 1e-6


def test_with_an_estimate_the_trailer_is_swept_where_the_estimate_puts_it_give_or_take_two_sigmas():
    from stack.safety.layer import widened

    p = VehicleParams()
    both = widened(p, 0.1, 0.0)
    assert (both.trailer_rear, both.trailer_front) == pytest.approx((p.trailer_rear + 0.1, p.trailer_front + 0.1))
    back = widened(p, 0.02, 0.0, shift=0.08)  # the estimate: 8 cm further back, within 2 cm
    assert back.trailer_rear == pytest.approx(p.trailer_rear + 0.10)
    assert back.trailer_front == pytest.approx(p.trailer_front - 0.06)  # its front is known to be further back
    assert widened(p, 0.02, math.radians(30.0), shift=-0.08).trailer_width == pytest.approx(p.trailer_width + 0.05)
