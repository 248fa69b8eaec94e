"""Trajectory refinement: the plan it returns is drivable on the rig model, or it keeps the search path and says why."""

from __future__ import annotations

import dataclasses
import math
import re
import time
from pathlib import Path

import numpy as np
import pytest

from stack.core.config import Goal, GoalTolerance, RefineConfig
from stack.core.map_context import MapContext
from stack.core.rig import advance_np
from stack.planning import clearance_cap
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.refinement import MIN_LEG, _goal_tolerance, _vanishing_legs, refine
from stack.core.world import World
from stack.scenario import load

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def parallel():
    sc = load(ROOT / "scenarios" / "parallel.yaml")
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    return sc, world, plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, sc.planner)


def test_the_refined_plan_replays_exactly_within_the_actuator_limits_and_ends_at_the_goal(parallel):
    sc, world, search = parallel
    plan = refine(search, world, sc.vehicle, sc.goal, sc.planner.refine, time.perf_counter)
    assert plan.refine.refined, plan.refine.reason
    assert plan.search is search
    x, steer = plan.x[0], plan.steer[0]
    for k in range(len(plan.t) - 1):
        x, steer = advance_np(x, steer, plan.u[k], plan.dt, 10, sc.vehicle)
    np.testing.assert_allclose(x, plan.x[-1], atol=1e-4)
    rate = np.abs(np.diff(plan.steer)) / plan.dt
    assert rate.max() <= sc.vehicle.max_steer_rate + 1e-9
    assert np.abs(plan.steer).max() <= sc.vehicle.max_steer + 1e-9
    assert plan.u[-1, 0] == 0.0 and abs(plan.u[-2, 0]) < 0.05  # it ends at rest
    tol = sc.planner.refine
    from stack.core.goal import goal_errors

    pos, yaw = goal_errors(plan.x[-1], sc.goal, sc.vehicle)
    assert pos <= tol.goal_position + 1e-6 and yaw <= tol.goal_yaw + 1e-6
    assert world.checker.clearance(plan.x).min() >= tol.clearance_floor


def test_a_failed_refinement_keeps_the_search_path_and_says_why_naming_the_stage_and_the_body(parallel):
    sc, world, search = parallel
    plan = refine(search, world, sc.vehicle, sc.goal, dataclasses.replace(sc.planner.refine, max_iter=1),
                  time.perf_counter)
    assert plan.refine is not None and not plan.refine.refined
    assert "IPOPT" in plan.refine.reason
    assert re.search(r"the (car|trailer) at stage \d+ \(t = [\d.]+ s\)", plan.refine.reason), plan.refine.reason
    np.testing.assert_array_equal(plan.x, search.x)


@pytest.mark.parametrize("gap", [0.2, 0.4])
def test_a_plan_that_backs_the_trailer_to_a_wall_is_refined_up_to_it(gap):
    """A walled 3.5 m bay, its end wall ``gap`` behind the trailer's rear face at the goal: with disc covers (whose
    discs stood 0.78 m out past the trailer's rear face) the problem was infeasible; with the exact bodies the plan
    is refined, ends at the goal, and keeps the floor from the map everywhere."""
    sc = load(ROOT / "scenarios" / "garage.yaml")
    back = -5.4 - sc.vehicle.trailer_rear - gap  # the end wall's inner face
    obstacles = [[(-2.05, back - 0.3), (2.05, back - 0.3), (2.05, back), (-2.05, back)],
                 [(-2.05, back), (-1.75, back), (-1.75, -2.5), (-2.05, -2.5)],
                 [(1.75, back), (2.05, back), (2.05, -2.5), (1.75, -2.5)], list(sc.world.obstacles[-1])]
    walled = World.build(sc.world.bounds, obstacles, sc.world.resolution)
    world = MapContext.build(walled, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    search = plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, sc.planner)
    plan = refine(search, world, sc.vehicle, sc.goal, sc.planner.refine, time.perf_counter)
    assert plan.refine.refined, plan.refine.reason
    cfg = sc.planner.refine
    assert world.checker.clearance(plan.x).min() >= cfg.clearance_floor
    from stack.core.goal import goal_errors

    pos, yaw = goal_errors(plan.x[-1], sc.goal, sc.vehicle)
    assert pos <= cfg.goal_position + 1e-6 and yaw <= cfg.goal_yaw + 1e-6
    assert np.abs(np.diff(plan.steer)).max() / plan.dt <= sc.vehicle.max_steer_rate + 1e-9


def test_the_goal_tolerance_is_the_tighter_of_the_refinements_and_the_scenarios():
    cfg = RefineConfig()
    loose = Goal(0.0, 0.0, 0.0, GoalTolerance(0.3, math.radians(5.0)))
    tight = Goal(0.0, 0.0, 0.0, GoalTolerance(0.005, math.radians(0.1)))
    assert _goal_tolerance(cfg, loose) == (cfg.goal_position, cfg.goal_yaw)
    assert _goal_tolerance(cfg, tight) == (0.005, math.radians(0.1))


def test_the_refined_plan_keeps_the_search_duration_plus_the_extra_time_whatever_the_padding(parallel):
    sc, world, search = parallel
    plan = refine(search, world, sc.vehicle, sc.goal, sc.planner.refine, time.perf_counter)
    extra = round(sc.planner.refine.extra_time / search.dt)
    # The solver's stages are rounded up to a multiple of 20 with rest stages; those are trimmed off again.
    assert len(plan.t) == len(search.t) + extra
    assert plan.refine.refined


def test_a_forward_then_reverse_plan_keeps_its_cusp_and_stops_there():
    sc = load(ROOT / "scenarios" / "three_point.yaml")
    cfg = sc.planner
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, cfg))
    search = plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, cfg)
    plan = refine(search, world, sc.vehicle, sc.goal, cfg.refine, time.perf_counter)
    assert plan.refine.refined, plan.refine.reason
    moving = plan.gear[plan.gear != 0]
    assert moving[0] == 1 and moving[-1] == -1 and np.count_nonzero(np.diff(moving)) == 1  # out, then back
    cusp = np.flatnonzero(plan.gear == -1)[0]
    assert plan.gear[cusp - 1] == 0 and plan.u[cusp - 1, 0] == 0.0  # at rest before it drives off in reverse
    x, steer = plan.x[0], plan.steer[0]
    for k in range(len(plan.t) - 1):
        x, steer = advance_np(x, steer, plan.u[k], plan.dt, 10, sc.vehicle)
    np.testing.assert_allclose(x, plan.x[-1], atol=1e-4)


def test_legs_too_short_to_matter_are_found_for_dropping():
    dt = 0.1
    speed = np.concatenate((np.full(20, 1.0), np.zeros(5), np.full(3, 1e-3), np.zeros(4), np.full(10, -1.0),
                            np.full(2, 0.2), [0.0]))
    out = _vanishing_legs(speed, dt)
    assert not out[:20].any() and out[25:28].all() and not out[32:42].any()  # 3 mm dropped, 2 m and 1 m kept
    assert 2 * 0.2 * dt < MIN_LEG and out[42:44].all()  # 4 cm forward at the end: dropped too
    assert not out[[20, 24, 28, 31, 44]].any()  # the rests are no legs


def test_a_long_reverse_loop_is_refined_and_its_states_are_the_replay_of_its_inputs():
    """Reverse gear alone from a start facing away from the bay: a 39 m loop round the aisle. The refinement's
    coarser integration and the plant's part by 1.4 mm over it (measured; reversing is unstable, so the gap
    grows along the way); the plan's states are the plant's replay of its inputs, exactly."""
    sc = load(ROOT / "scenarios" / "three_point.yaml")
    cfg = dataclasses.replace(sc.planner, allow_forward=False)
    start = dataclasses.replace(sc.start, x=18.0, y=4.5)
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, cfg))
    search = plan_hybrid_astar(world, sc.vehicle, start, sc.goal, cfg)
    assert np.all(search.gear[:-1] == -1)
    plan = refine(search, world, sc.vehicle, sc.goal, cfg.refine, time.perf_counter)
    assert plan.refine.refined, plan.refine.reason
    x, steer = plan.x[0], plan.steer[0]
    for k in range(len(plan.t) - 1):
        x, steer = advance_np(x, steer, plan.u[k], plan.dt, cfg.refine.check_substeps, sc.vehicle)
        np.testing.assert_allclose(x, plan.x[k + 1], atol=1e-9)


def test_a_rig_with_a_short_hitch_refines_without_overflowing_the_soft_min():
    """Its IPOPT iterates once went where the affine clearance models put a body 20 m inside an obstacle, and the
    unshifted soft-min's exponentials overflowed into NaN ('Invalid_Number_Detected'); shifted by each body's own
    smallest gap they stay in range."""
    sc = load(ROOT / "scenarios" / "three_point.yaml")
    rig = dataclasses.replace(sc.vehicle, hitch_offset=0.9)
    world = MapContext.build(sc.world, rig, clearance_cap(rig, sc.planner))
    search = plan_hybrid_astar(world, rig, sc.start, sc.goal, sc.planner)
    plan = refine(search, world, rig, sc.goal, sc.planner.refine, time.perf_counter)
    assert plan.refine.refined, plan.refine.reason
