"""The goal connection that pulls forward and reverses onto the goal's line (stack.planning.pull_shot): its
corridor, the shuffle it drives, and what it buys the search with both gears."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

from stack.core.config import Goal, GoalTolerance, PlannerConfig
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.map_context import MapContext
from stack.core.plan import gears_of
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.line_shot import LOOK_AHEADS, LineKernel, line_shot
from stack.planning.pull_shot import pull_due, pull_shot
from stack.planning.safety import SafetyChecker
from stack.scenario import load

P = VehicleParams()
OPEN = World.build((-40.0, -40.0, 40.0, 40.0), [], 0.1)
GOAL = Goal(0.0, -5.6, math.pi / 2, GoalTolerance(0.3, math.radians(5.0)))
TARGET = (GOAL.x, GOAL.y, GOAL.yaw)
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _checker(world: World = OPEN) -> SafetyChecker:
    cfg = PlannerConfig()
    return SafetyChecker.build(MapContext.build(world, P, clearance_cap(P, cfg)), cfg)


def _askew() -> np.ndarray:
    """The trailer 0.3 m past the goal, 0.45 m beside its line and 12 deg off its heading, the car folded 20 deg:
    the node three_point's worst start connected from (measured)."""
    return state_from_trailer(-0.45, -5.93, GOAL.yaw - math.radians(12.3), math.radians(-19.9), P)


def test_the_corridor_is_the_goals_depth_near_its_line_and_heading():
    assert pull_due(-0.45, -5.93, GOAL.yaw - math.radians(12.3), TARGET)
    assert not pull_due(0.0, 0.0, GOAL.yaw, TARGET)  # 5.6 m before the goal: the line connection's business
    assert not pull_due(0.0, -7.0, GOAL.yaw, TARGET)  # 1.4 m past it
    assert not pull_due(2.0, -5.6, GOAL.yaw, TARGET)  # 2 m beside the line
    assert not pull_due(0.0, -5.6, GOAL.yaw + math.radians(45.0), TARGET)


def test_an_askew_trailer_at_the_goals_depth_is_pulled_out_and_reversed_in_where_the_line_alone_fails():
    x0, safety, kernel = _askew(), _checker(), LineKernel.build(P, 0.1, len(LOOK_AHEADS))
    assert line_shot(x0, GOAL, 1.0, 0.1, safety, P, kernel) is None
    shot = pull_shot(x0, GOAL, 1.0, 0.1, safety, P, kernel)
    assert shot is not None
    xs, us = shot
    assert len(us) == len(xs) - 1 and np.abs(us[:, 1]).max() <= P.max_steer + 1e-9
    gears = gears_of(us[:, 0])
    changes = np.count_nonzero(np.diff(gears[gears != 0]))
    assert gears[0] == 1 and gears[-1] == -1 and changes == 1  # forward, one stop, reverse
    end = trailer_axle(xs[-1], P)
    assert math.hypot(end[0] - GOAL.x, end[1] - GOAL.y) <= GOAL.tolerance.position
    assert abs(xs[-1, 3] - GOAL.yaw) <= GOAL.tolerance.yaw
    assert safety.screen(xs[None])[0][0]


def test_a_blocked_pull_is_refused_and_outside_the_corridor_nothing_is_driven():
    ahead = World.build((-40.0, -40.0, 40.0, 40.0), [np.array([[-3.0, 2.5], [3.0, 2.5], [3.0, 2.7], [-3.0, 2.7]])],
                        0.1)  # a wall 1.5 m in front of the car's bumper: less than the shortest pull
    assert _checker(ahead).screen(_askew()[None, None])[0][0]
    assert pull_shot(_askew(), GOAL, 1.0, 0.1, _checker(ahead), P) is None
    assert pull_shot(state_from_trailer(0.0, 3.0, GOAL.yaw, 0.0, P), GOAL, 1.0, 0.1, _checker(), P) is None


# Measured, the search alone from three_point's worst start of bench/planner.py's grid (10, 3, facing away): 1820
# expansions without the pull-out connection, 780 with it. The test asks for fewer than three quarters.
def test_the_pull_out_cuts_the_worst_start_facing_away_from_the_bay_and_is_switched_in_the_config():
    sc = load(SCENARIOS / "three_point.yaml")
    start = dataclasses.replace(sc.start, x=10.0, y=3.0, yaw=math.pi, hitch=0.0)
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    counts = {}
    for on in (True, False):
        cfg = dataclasses.replace(sc.planner, pull_shot=on, time_budget=600.0,
                                  refine=dataclasses.replace(sc.planner.refine, enabled=False))
        assert cfg.allow_forward
        counts[on] = plan_hybrid_astar(world, sc.vehicle, start, sc.goal, cfg).stats.expansions
    assert counts[True] < 0.75 * counts[False], counts


def test_a_search_tries_at_most_its_budget_and_only_tries_from_the_corridor_use_it_up():
    from stack.planning.pull_shot import PullTries

    safety, kernel = _checker(), LineKernel.build(P, 0.1, len(LOOK_AHEADS))
    tries = PullTries(1)
    outside = state_from_trailer(0.0, 3.0, GOAL.yaw, 0.0, P)
    assert pull_shot(outside, GOAL, 1.0, 0.1, safety, P, kernel, tries) is None and tries.left == 1
    assert pull_shot(_askew(), GOAL, 1.0, 0.1, safety, P, kernel, tries) is not None and tries.left == 0
    assert pull_shot(_askew(), GOAL, 1.0, 0.1, safety, P, kernel, tries) is None  # none left


def test_a_pull_out_is_held_until_its_grace_is_up_or_the_search_ends_and_a_cheaper_path_wins():
    from stack.planning.pull_shot import PullTries

    a, b, c = ((np.full((2, 4), v), np.zeros((1, 2))) for v in (1.0, 2.0, 3.0))
    tries = PullTries(grace=100, until=1000)
    assert tries.due(math.inf, 0) is None and tries.take()  # nothing held, tries left
    tries.hold(a, 30.0, 310)
    assert not tries.take()  # while one is held, no more are tried
    tries.hold(b, 35.0, 320)  # costlier: not kept
    assert tries.due(1e9, 409) is None and tries.due(1e9, 410) is a  # grace counted from the first hold
    assert tries.due(0.0, 350) is None and tries.due(math.inf, 350) is a  # the search is over
    assert tries.cheaper(c, 29.0) is c and tries.cheaper(c, 31.0) is a
    tries.hold(b, 20.0, 500)
    assert tries.cheaper(c, 25.0) is b and tries.due(0.0, 410) is b  # the grace still runs from 310
    late = PullTries(grace=600, until=1000)
    late.hold(a, 30.0, 780)
    assert late.due(0.0, 999) is None and late.due(0.0, 1000) is a  # never held past the 1000th


def test_a_connections_cost_is_its_travel_forward_priced_and_its_gear_changes():
    from stack.planning.pull_shot import connection_cost

    u = np.array([[1.0, 0.2], [1.0, 0.0], [0.0, 0.0], [-0.5, 0.1], [-0.5, 0.0]])
    # 0.2 m forward at 1.5, 0.1 m in reverse, from a reverse node: two gear changes at 2.0.
    assert math.isclose(connection_cost(u, 0.1, -1, 1.5, 2.0), 0.2 * 1.5 + 0.1 + 2 * 2.0)
    assert math.isclose(connection_cost(u, 0.1, 1, 1.5, 2.0), 0.2 * 1.5 + 0.1 + 2.0)
    assert math.isclose(connection_cost(u, 0.1, 0, 1.5, 2.0), 0.2 * 1.5 + 0.1 + 2.0)  # the start has no gear


def test_a_pull_out_held_back_gives_way_to_the_shorter_plan_the_search_finds_later(monkeypatch):
    """The aisle's own start with both gears: a pull-out is found at the 300th expansion, twice as long as the
    reverse plan the search alone finds some ninety expansions later (measured); held back, it gives way."""
    import functools

    import stack.planning.hybrid_astar as hybrid_astar
    from stack.planning.pull_shot import PullTries

    sc = load(SCENARIOS / "aisle_crossing.yaml")
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    base = dataclasses.replace(sc.planner, allow_forward=True, time_budget=600.0,
                               refine=dataclasses.replace(sc.planner.refine, enabled=False))

    def length(cfg):
        x = plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, cfg).x
        return float(np.sum(np.hypot(*np.diff(x[:, :2], axis=0).T)))

    held, alone = length(base), length(dataclasses.replace(base, pull_shot=False))
    monkeypatch.setattr(hybrid_astar, "PullTries", functools.partial(PullTries, grace=0))
    at_once = length(base)
    assert held == alone and at_once > 1.5 * alone, (held, alone, at_once)
