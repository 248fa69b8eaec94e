"""The tick loop: the plant under a controller, the realisation applied, the stop rules, and faults contained."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stack.control import OpenLoopReplay
from stack.control.demo import straight_reverse
from stack.core.config import (DisturbanceConfig, Goal, GoalTolerance, HitchSensor, PoseSensor, Push, SensorsConfig,
                               SimConfig)
from stack.core.records import ControlOutput, Diagnostics
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.loop import LoopSetup, run
from stack.sim.disturbances import realise
from stack.sim.plant import Plant
from stack.sinks.memory import MemorySink

P = VehicleParams()
NONE = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                         process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                         initial_yaw_offset=0.0)
REF = straight_reverse(P, duration=5.0)  # trailer axle from (0, 0) to (-5, 0), heading +x
GOAL = Goal(x=-5.0, y=0.0, yaw=0.0, tolerance=GoalTolerance(position=0.05, yaw=math.radians(1.0)))


def setup(cfg: DisturbanceConfig = NONE, seed: int = 0, sim: SimConfig = SimConfig(settle_time=2.0),
          sensors: SensorsConfig = SensorsConfig.exact()) -> LoopSetup:
    world = World.build((-20.0, -10.0, 10.0, 10.0), [], 0.1)
    plant = Plant(P, 0.1, 10, FootprintChecker.build(world, P))
    return LoopSetup(REF, plant, realise(cfg, 100, 0.1, np.random.SeedSequence(seed), sensors), GOAL, sim)


def test_replaying_an_exact_plan_without_disturbances_ends_at_the_goal_when_the_plan_does():
    res = run("open_loop", setup(), OpenLoopReplay(REF), [])
    assert res.outcome == "goal"
    assert res.t[-1] == REF.duration
    assert np.abs(res.e_ct).max() < 1e-9


def test_a_push_moves_the_rig_on_its_tick_and_the_replay_carries_the_offset():
    cfg = dataclasses.replace(NONE, push=Push(time=2.0, dx=0.0, dy=0.3, dyaw=0.0))
    res = run("open_loop", setup(cfg), OpenLoopReplay(REF), [])
    assert abs(res.e_ct[19]) < 1e-9 and abs(res.e_ct[20] - 0.3) < 1e-9
    assert res.outcome == "time_limit"  # 0.3 m off, outside the 0.05 m goal tolerance


def test_sinks_see_every_tick_and_the_measurement_carries_its_noise():
    sensors = SensorsConfig(PoseSensor(position_noise=0.01, yaw_noise=0.0), HitchSensor(noise=0.0, bias=0.0))
    sink = MemorySink()
    res = run("open_loop", setup(seed=3, sensors=sensors), OpenLoopReplay(REF), [sink])
    assert len(sink.records) == len(res.t)
    noise = res.x_measured - res.x
    assert 0.005 < noise[:, :2].std() < 0.015 and np.all(noise[:, 2:] == 0.0)


def test_the_hitch_sensor_bias_shows_in_the_measured_trailer_yaw_alone():
    sensors = SensorsConfig(PoseSensor(0.0, 0.0), HitchSensor(noise=0.0, bias=math.radians(0.3)))
    res = run("open_loop", setup(sensors=sensors), OpenLoopReplay(REF), [])
    error = res.x_measured - res.x
    np.testing.assert_allclose(error[:, :3], 0.0, atol=1e-12)
    np.testing.assert_allclose(error[:, 3], -math.radians(0.3), atol=1e-12)  # measured hitch = true + bias


class _Broken:
    """A controller that returns NaN from the third tick on."""

    def __init__(self):
        self.k = 0

    def step(self, t, measured):
        self.k += 1
        u = np.array([-1.0, 0.0]) if self.k < 3 else np.array([np.nan, np.nan])
        return ControlOutput(u, Diagnostics())


def test_a_non_finite_command_never_reaches_the_plant():
    res = run("closed_loop", setup(), _Broken(), [])
    assert np.all(np.isfinite(res.x)) and np.all(np.isfinite(res.u_applied))
    assert res.failed[2:].all() and not res.failed[:2].any()
    assert np.all(res.u_applied[2:, 0] == 0.0)


def test_stop_ends_the_run_between_ticks():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 7

    res = run("open_loop", setup(), OpenLoopReplay(REF), [], stop)
    assert res.outcome == "interrupted" and len(res.t) == 7


class _Retargeting(OpenLoopReplay):
    """A replay that takes new references (what the loop's replanning needs), remembering them."""

    def __init__(self, reference):
        super().__init__(reference)
        self.targets = []

    def retarget(self, reference) -> None:
        self.targets.append(reference)
        self._reference = reference


def _plan_of(ref):
    """A stand-in plan with the reference's samples."""
    from stack.core.plan import ExploredTree, Plan, PlanStats

    empty = np.zeros((0, 2, 2))
    return Plan(ref.t - ref.t[0], ref.x, ref.u, np.sign(ref.u[:, 0]).astype(np.int8),
                ExploredTree(empty, empty, np.zeros(0, dtype=bool)), PlanStats("test", "found", 0, 0, 0.0))


def _replanning(max_replans: int, calls: list):
    from stack.core.config import ReplanConfig
    from stack.loop import Replanning

    def plan_from(measured, avoid=(), vehicle=None):
        calls.append(measured)
        return _plan_of(REF)

    return Replanning(ReplanConfig(max_cross_track=0.5, max_replans=max_replans, min_interval=0.5), plan_from, P)


def test_a_drift_beyond_the_threshold_replans_within_the_budget_and_the_sinks_see_the_new_plan():
    calls, sink = [], MemorySink()
    controller = _Retargeting(REF)
    res = run("closed_loop", setup(dataclasses.replace(NONE, initial_offset=0.8)), controller, [sink],
              replanning=_replanning(2, calls))
    # The replay never corrects the 0.8 m offset, so the trigger fires at once and again after min_interval.
    assert len(calls) == 2 and list(res.replan_times) == [0.0, 0.5]
    assert len(controller.targets) == 2 and controller.targets[1].t[0] == 0.5  # times from the adoption
    assert [r.k for r in sink.records if r.replan is not None] == [0, 5]


def test_a_controller_that_cannot_retarget_is_never_replanned_for():
    calls = []
    res = run("closed_loop", setup(dataclasses.replace(NONE, initial_offset=0.8)), OpenLoopReplay(REF), [],
              replanning=_replanning(3, calls))
    assert calls == [] and len(res.replan_times) == 0


def test_the_run_gets_room_to_wait_at_each_cusp(out_and_back):
    """A tracker may hold its reference at a cusp for controller.cusp.max_wait: the run's tick budget allows it."""
    ref = out_and_back()
    long_enough = realise(NONE, 400, 0.1, np.random.SeedSequence(0), SensorsConfig.exact())
    plain = dataclasses.replace(setup(), reference=ref, realisation=long_enough)
    waiting = dataclasses.replace(plain, cusp_wait=5.0)
    assert len(ref.cusps) == 1 and waiting.max_ticks(ref) < long_enough.ticks
    assert waiting.max_ticks(ref) == plain.max_ticks(ref) + 50  # 5 s at 0.1 s


class _AlwaysYielding(_Retargeting):
    """A replay that says it is waiting for a moving obstacle at every tick."""

    def step(self, t, measured):
        out = super().step(t, measured)
        return ControlOutput(out.u, dataclasses.replace(out.diagnostics, yielding=True))


def test_waiting_too_long_for_moving_obstacles_replans_around_where_they_stand():
    from stack.core.config import ReplanConfig
    from stack.core.geometry import box_polygon
    from stack.core.moving import MovingObstacle
    from stack.loop import Replanning

    walker = MovingObstacle.build("walker", box_polygon(0.0, 0.0, 0.5, 0.5, 0.0),
                                  [(0.0, -8.0, 5.0, 0.0), (10.0, -8.0, -5.0, 0.0)])
    base = setup()
    moving_setup = dataclasses.replace(base, plant=dataclasses.replace(base.plant, moving=(walker,)))
    calls = []

    def plan_from(measured, avoid=(), vehicle=None):
        calls.append(avoid)
        return _plan_of(REF)

    cfg = ReplanConfig(moving_max_wait=1.0, max_replans=1)
    res = run("closed_loop", moving_setup, _AlwaysYielding(REF), [], replanning=Replanning(cfg, plan_from, P))
    # Waiting starts with the first tick's diagnostics; after 1 s of it the loop replans, once (the budget).
    assert len(calls) == 1 and list(res.replan_times) == [1.0]
    (footprint,) = calls[0]
    np.testing.assert_allclose(footprint, walker.polygon_at(1.0))
    assert res.yielding.all() and np.isfinite(res.moving_clearance).all()


class _Fixed:
    """A replay that keeps the trailer fixes it is given."""

    def __init__(self, reference):
        self.inner, self.fixes = OpenLoopReplay(reference), []

    def step(self, t, measured):
        return self.inner.step(t, measured)

    def observe_trailer(self, t, fix):
        self.fixes.append((t, np.array(fix)))


def test_a_controller_that_takes_trailer_fixes_gets_them_at_the_sensors_rate_before_its_step():
    from stack.core.config import TrailerPoseSensor
    from stack.core.kinematics import trailer_axle

    sensors = SensorsConfig(PoseSensor(0.0, 0.0), HitchSensor(0.0, 0.0), TrailerPoseSensor(2.0, 0.0, 0.0))
    ctrl = _Fixed(REF)
    res = run("closed_loop", setup(sensors=sensors), ctrl, [])
    times = [t for t, _ in ctrl.fixes]
    np.testing.assert_allclose(times, res.t[::5][:len(times)], atol=1e-9)  # 2 Hz at 0.1 s ticks
    assert len(times) == len(res.t[::5])
    for (t, fix), x in zip(ctrl.fixes, res.x[::5]):
        np.testing.assert_allclose(fix, [*trailer_axle(x, P), x[3]], atol=1e-12)


class _Estimating(_Retargeting):
    """A replay whose observer reports the trailer 0.12 m longer than believed (the hitch sensor exact)."""

    def step(self, t, measured):
        from stack.core.records import GeometryEstimate

        out = super().step(t, measured)
        g = GeometryEstimate(P.hitch_offset, P.trailer_wheelbase + 0.12, 0.0, 0.01, 0.01, 0.0, 0.01)
        return ControlOutput(out.u, dataclasses.replace(out.diagnostics, geometry=g))


def test_an_estimate_that_moves_the_planned_trailer_beyond_the_threshold_replans_for_the_rig_as_estimated():
    from stack.core.config import ReplanConfig
    from stack.loop import Replanning, estimate_shift

    estimated = dataclasses.replace(P, trailer_wheelbase=P.trailer_wheelbase + 0.12)
    assert abs(estimate_shift(REF, 0.0, P, estimated) - 0.12) < 1e-9  # a straight rig: the length's own change
    rigs = []

    def plan_from(measured, avoid=(), vehicle=None):
        rigs.append(vehicle)
        return _plan_of(REF)

    # Once replanned for the estimate, the plan's trailer is where the estimate puts it: no second replan in the
    # rest of the run (5 s), though min_interval (2 s) would allow two more.
    for threshold, replans in ((0.1, 1), (0.15, 0), (0.0, 0)):
        rigs.clear()
        res = run("closed_loop", setup(), _Estimating(REF), [],
                  replanning=Replanning(ReplanConfig(max_estimate_shift=threshold), plan_from, P))
        assert len(res.replan_times) == replans and res.t[-1] >= 5.0, threshold
        assert rigs == [estimated] * replans
