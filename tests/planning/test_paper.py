"""The paper's Hybrid A* (Section IV) on the perpendicular scenario, and its search mechanics."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

import stack.planning.paper as paper
from stack.core.config import Goal, GoalTolerance, PlannerConfig, StartPose
from stack.core.goal import goal_errors, in_goal
from stack.core.inverse import (
    admissible_virtual_steer,
    rear_speed_for_trailer_speed,
    steer_for_virtual,
    virtual_for_steer,
)
from stack.core.kinematics import state_from_trailer, trailer_speed
from stack.core.map_context import MapContext
from stack.core.plan import PlanningFailed
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.planning import clearance_cap
from stack.planning.paper import paper_cost, plan_paper, primitive_inputs
from stack.scenario import load

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _map(world: World, p: VehicleParams, cfg: PlannerConfig = PlannerConfig()) -> MapContext:
    """The map context the pipeline builds once per scenario."""
    return MapContext.build(world, p, clearance_cap(p, cfg))


@pytest.fixture(scope="module")
def perpendicular():
    # The scenario may name another planner; this module is about the paper's, with the scenario's budget.
    sc = load(SCENARIOS / "perpendicular.yaml")
    sc = dataclasses.replace(sc, planner=dataclasses.replace(sc.planner, algorithm="paper"))
    return sc, plan_paper(_map(sc.world, sc.vehicle), sc.vehicle, sc.start, sc.goal, sc.planner)


def _blocks(plan, cfg: PlannerConfig):
    """Sample indices where each primitive starts: every T / dt samples."""
    per = int(round(cfg.paper.step_time / plan.dt))
    return per, range(0, len(plan.t) - 1, per)


def test_perpendicular_plans(perpendicular):
    sc, plan = perpendicular
    assert plan.stats.reason == "found"
    assert plan.stats.algorithm == "paper"
    assert plan.stats.expansions >= 1 and plan.stats.generated >= 3
    assert plan.x.shape == (len(plan.t), 4) and plan.u.shape == (len(plan.t), 2)
    np.testing.assert_allclose(plan.x[0], sc.start_state(), atol=1e-12)
    assert 0.0 < plan.dt <= 0.1 + 1e-12
    np.testing.assert_allclose(np.diff(plan.t), plan.dt, atol=1e-12)
    # Row k's inputs hold from t_k to t_k+1, so the last row is at rest.
    assert plan.u[-1, 0] == 0.0 and plan.gear[-1] == 0
    assert np.all(plan.gear[:-1] == -1)  # the paper's planner only reverses


def test_plan_replays_exactly_under_its_own_inputs(perpendicular):
    sc, plan = perpendicular
    x = plan.x[0].copy()
    worst = 0.0
    for k in range(len(plan.t) - 1):
        x = hold(x, plan.u[k], plan.dt, sc.vehicle)
        worst = max(worst, float(np.abs(x - plan.x[k + 1]).max()))
    assert worst < 1e-9


def test_plan_stays_within_the_steering_limits(perpendicular):
    sc, plan = perpendicular
    v = sc.vehicle
    assert np.all(np.abs(plan.u[:, 1]) <= v.max_steer + 1e-12)
    hitch = plan.x[:, 2] - plan.x[:, 3]
    assert np.all(np.abs(hitch) <= v.max_hitch)
    # The virtual steer each primitive realises at its start (eq. 15) is within the paper's delta_T,ub2.
    per, starts = _blocks(plan, sc.planner)
    dt_virtual = virtual_for_steer(hitch[list(starts)], plan.u[list(starts), 1], v)
    assert np.all(np.abs(dt_virtual) <= v.max_virtual_steer + 1e-9)


def test_both_bodies_clear_every_obstacle_along_the_whole_path(perpendicular):
    sc, plan = perpendicular
    checker = FootprintChecker.build(sc.world, sc.vehicle)
    assert float(checker.clearance(plan.x).min()) >= 0.0
    # Between samples too: re-integrate each 0.1 s hold in ten sub-steps.
    dense = [plan.x[0]]
    x = plan.x[0]
    for u in plan.u[:-1]:
        for _ in range(10):
            x = hold(x, u, plan.dt / 10, sc.vehicle)
            dense.append(x)
    assert float(checker.clearance(np.array(dense)).min()) >= 0.0


def test_plan_ends_within_the_goal_tolerance(perpendicular):
    sc, plan = perpendicular
    assert in_goal(plan.x[-1], sc.goal, sc.vehicle)
    pos, yaw = goal_errors(plan.x[-1], sc.goal, sc.vehicle)
    assert pos <= sc.goal.tolerance.position and yaw <= sc.goal.tolerance.yaw
    # Termination is on the first branch to reach the goal: the previous node was not already there.
    per, _ = _blocks(plan, sc.planner)
    assert not in_goal(plan.x[-1 - per], sc.goal, sc.vehicle)


def _three_primitives(x: np.ndarray, v_t: float, p: VehicleParams) -> np.ndarray:
    """Section IV-C from the inverse-kinematics functions: max left, max right, intermediate (eqs. 9, 10, 15-17)."""
    hitch = x[2] - x[3]
    lo, hi = admissible_virtual_steer(hitch, p)
    delta_t = np.array([hi, lo, 0.5 * (lo + hi)])
    return np.stack((rear_speed_for_trailer_speed(v_t, hitch, delta_t), steer_for_virtual(hitch, delta_t, p)), -1)


def test_each_primitive_is_one_of_the_three_eq17_virtual_steers(perpendicular):
    sc, plan = perpendicular
    pc = sc.planner.paper
    per, starts = _blocks(plan, sc.planner)
    assert per == 10  # T = 1 s at 0.1 s
    used = set()
    for s in starts:
        block = plan.u[s:s + per]
        assert np.all(block == block[0]), "inputs must be constant along a primitive"
        options = _three_primitives(plan.x[s], pc.trailer_speed, sc.vehicle)
        match = np.nonzero(np.all(np.abs(options - block[0]) < 1e-12, axis=1))[0]
        assert match.size >= 1, f"primitive at t = {plan.t[s]:.1f} s is not one of the three"
        used.add(int(match[0]))
        # Eq. (9): the trailer starts each primitive at V_T = -1 m/s.
        v_t = trailer_speed(plan.x[s, 2], plan.x[s, 3], block[0, 0], block[0, 1], sc.vehicle)
        assert v_t == pytest.approx(pc.trailer_speed, abs=1e-12)
    assert len(used) >= 2  # the path really mixes primitives


def test_primitive_inputs_respect_the_steer_limit_at_any_hitch():
    # The planner's contract with the rig: each primitive is either absent (no admissible virtual steer) or
    # within +-max_steer, whatever the hitch angle a node ends at.
    p = VehicleParams()
    for hitch_deg in np.arange(-89.0, 89.5, 0.5):
        x = state_from_trailer(0.0, 0.0, 0.0, math.radians(hitch_deg), p)
        u = primitive_inputs(x, -1.0, p)
        if u is not None:
            assert np.all(np.abs(u[:, 1]) <= p.max_steer + 1e-9), f"hitch {hitch_deg} deg: {np.degrees(u[:, 1])}"


def test_cost_is_eqs_12_to_14():
    p = VehicleParams()
    goal = Goal(x=1.0, y=-2.0, yaw=math.radians(90.0))
    cfg = PlannerConfig().paper
    x = state_from_trailer(2.0, 0.0, math.radians(60.0), 0.1, p)
    e = np.array([1.0, 2.0, math.radians(-30.0)])
    expected = 2 * e[0] ** 2 + 2 * e[1] ** 2 + 3 * e[2] ** 2 + 0.1 * 7
    assert paper_cost(x, 7, goal, cfg, p) == pytest.approx(expected, rel=1e-12)
    # Yaw errors wrap: 350 deg away is 10 deg away.
    x_wrap = state_from_trailer(1.0, -2.0, math.radians(90.0 + 350.0), 0.0, p)
    assert paper_cost(x_wrap, 0, goal, cfg, p) == pytest.approx(3 * math.radians(10.0) ** 2, rel=1e-9)


def test_dead_end_nodes_fall_back_to_the_next_entry(perpendicular):
    # The perpendicular search meets nodes whose three branches all collide, and still finds its plan.
    sc, plan = perpendicular
    groups = plan.explored.collided.reshape(-1, 3)  # one row of three branches per expansion
    assert groups.all(axis=1).any()
    assert plan.stats.reason == "found"


def test_fallback_expands_the_second_lowest_entry(monkeypatch):
    """Force the best child of the start to be a dead end and check the next expansion is the runner-up.

    A spy on the rollout records the node each expansion starts from; the centre-line test is wrapped so that
    the second expansion's branches (the best child's) all collide.
    """
    p = VehicleParams()
    world = World.build((-30.0, -30.0, 30.0, 30.0), [])
    start = StartPose(x=0.0, y=0.0, yaw=0.0, hitch=math.radians(10.0))
    goal = Goal(x=-8.0, y=3.0, yaw=math.radians(30.0), tolerance=GoalTolerance(0.3, math.radians(5.0)))
    cfg = dataclasses.replace(PlannerConfig(), algorithm="paper", max_expansions=4)

    expanded_from, calls = [], {"n": 0}
    real_rollout, real_collides = paper.hold_rollout, paper.centreline_collides

    def spy_rollout(x0, u, dt, steps, vp):
        expanded_from.append(np.array(x0))
        return real_rollout(x0, u, dt, steps, vp)

    def blocking_collides(grid, pts):
        calls["n"] += 1
        hit = real_collides(grid, pts)
        return np.ones_like(hit) if calls["n"] == 3 else hit  # call 1: the start check; 2, 3, ...: expansions

    monkeypatch.setattr(paper, "hold_rollout", spy_rollout)
    monkeypatch.setattr(paper, "centreline_collides", blocking_collides)
    with pytest.raises(PlanningFailed) as err:
        plan_paper(_map(world, p), p, start, goal, cfg)
    assert err.value.reason == "budget"
    assert len(expanded_from) == 4
    explored = err.value.explored
    assert explored.collided.reshape(-1, 3)[1].all()  # the forced dead end

    # Children of the start, ranked by eq. (14) with N_A = 1.
    x0 = expanded_from[0]
    u = primitive_inputs(x0, cfg.paper.trailer_speed, p)
    steps = int(round(cfg.paper.step_time / cfg.sample_dt))
    ends = real_rollout(x0, u, cfg.paper.step_time / steps, steps, p)[-1]
    order = np.argsort([paper_cost(e, 1, goal, cfg.paper, p) for e in ends])
    np.testing.assert_allclose(expanded_from[1], ends[order[0]], atol=1e-12)  # best child first ...
    np.testing.assert_allclose(expanded_from[2], ends[order[1]], atol=1e-12)  # ... a dead end, so the runner-up


def test_start_in_collision_is_a_typed_failure():
    p = VehicleParams()
    world = World.build((-30.0, -30.0, 30.0, 30.0), [[[-1, -1], [1, -1], [1, 1], [-1, 1]]])
    with pytest.raises(PlanningFailed) as err:
        plan_paper(_map(world, p), p, StartPose(x=0.0, y=0.0), Goal(x=-10.0, y=0.0), PlannerConfig(algorithm="paper"))
    assert err.value.reason == "start_in_collision"
    assert err.value.stats.expansions == 0


def test_budget_exhaustion_is_a_typed_failure(perpendicular):
    sc, _ = perpendicular
    cfg = dataclasses.replace(sc.planner, max_expansions=5)
    with pytest.raises(PlanningFailed) as err:
        plan_paper(_map(sc.world, sc.vehicle), sc.vehicle, sc.start, sc.goal, cfg)
    assert err.value.reason == "budget"
    assert err.value.stats.expansions == 5
    assert len(err.value.explored.collided) == err.value.stats.generated
