"""Hybrid A*'s goal test (stack.planning.goal_test): the tightened goal and the fine re-check of a path."""

from __future__ import annotations

import math

import numpy as np

from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.geometry import box_polygon
from stack.core.kinematics import state_from_trailer
from stack.core.map_context import MapContext
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.goal_test import GoalTest, precise_goal
from stack.planning.safety import SafetyChecker

P = VehicleParams()
CFG = PlannerConfig()


def _test(obstacles=(), goal: Goal = Goal(0.0, 0.0, 0.0)) -> GoalTest:
    world = World.build((-30.0, -10.0, 20.0, 10.0), list(obstacles), 0.1)
    safety = SafetyChecker.build(MapContext.build(world, P, clearance_cap(P, CFG)), CFG)
    return GoalTest(precise_goal(goal, CFG), safety, 10.0, 5, P)


def test_precise_goal_takes_the_tighter_of_the_scenario_and_the_planner():
    loose = Goal(1.0, 2.0, 0.5, GoalTolerance(0.3, math.radians(5.0)))
    tight = precise_goal(loose, CFG)
    assert (tight.x, tight.y, tight.yaw) == (1.0, 2.0, 0.5)
    assert tight.tolerance.position == CFG.goal_position and tight.tolerance.yaw == CFG.goal_yaw
    tighter = Goal(1.0, 2.0, 0.5, GoalTolerance(0.05, math.radians(1.0)))
    assert precise_goal(tighter, CFG).tolerance == tighter.tolerance


def test_reached_uses_the_tightened_tolerance():
    t = _test()
    assert t.reached(state_from_trailer(0.0, 0.0, 0.0, 0.3, P))  # the hitch does not matter
    assert t.reached(state_from_trailer(0.09, 0.0, math.radians(1.9), 0.0, P))
    assert not t.reached(state_from_trailer(0.11, 0.0, 0.0, 0.0, P))  # inside the scenario's 0.3 m, not 0.1 m
    assert not t.reached(state_from_trailer(0.0, 0.0, math.radians(2.1), 0.0, P))


def test_accept_re_checks_between_the_samples():
    """A 10 m straight reverse whose samples are clear, with a wall between them (as in the safety tests)."""
    x0 = state_from_trailer(0.0, 0.0, 0.0, 0.0, P)
    u = np.array([[-1.0, 0.0], [0.0, 0.0]])
    path = (np.stack((x0, hold(x0, u[0], 10.0, P))), u)
    assert _test().accept(path)
    assert not _test([box_polygon(-1.55, 0.0, 0.1, 6.0, 0.0)]).accept(path)


def test_reached_agrees_with_in_goal_on_random_states():
    from stack.core.goal import in_goal

    goal = Goal(1.0, -0.5, math.radians(175.0))  # near the +-pi wrap, where a yaw error could go wrong
    t = _test(goal=goal)
    rng = np.random.default_rng(7)
    poses = np.stack([rng.normal(1.0, 0.1, 4000), rng.normal(-0.5, 0.1, 4000),
                      rng.normal(goal.yaw, math.radians(3.0), 4000), rng.uniform(-0.5, 0.5, 4000)], axis=-1)
    x = np.stack([state_from_trailer(*pose, P) for pose in poses])
    fast = np.array([t.reached(s) for s in x])
    np.testing.assert_array_equal(fast, in_goal(x, t.goal, P))
    assert 0.05 < fast.mean() < 0.95  # both outcomes well represented
