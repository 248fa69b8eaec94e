"""The default planner (stack.planning.hybrid_astar) end to end: shipped scenarios, hard safety of every
returned path, exact replay, narrow bays, typed failures, forward gear and determinism."""

from __future__ import annotations

import dataclasses
import itertools
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from stack.core.config import Goal, StartPose
from stack.core.footprint import self_overlap
from stack.core.goal import goal_errors
from stack.core.kinematics import state_from_trailer
from stack.core.map_context import MapContext
from stack.core.plan import PlanningFailed
from stack.core.rig import hold
from stack.core.world import FootprintChecker
from stack.planning import clearance_cap, plan
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.safety import SafetyChecker
from stack.scenario import load, parse

SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
DATA = Path(__file__).resolve().parents[1] / "data" / "planning"
SHIPPED = ("perpendicular", "parallel")
POS_TOL, YAW_TOL = 0.10, math.radians(2.0)  # the precision target for the final trailer pose


def _map(sc, cfg=None) -> MapContext:
    """The scenario's map context, as the pipeline builds it once per scenario."""
    return MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, cfg or sc.planner))


def _plan(sc, **cfg):
    return plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, sc.goal, dataclasses.replace(sc.planner, **cfg))


def _search_only(cfg):
    """The config without the trajectory refinement that ``plan`` runs after the search: this module is about
    the search's own path (a refined plan drives the actuator model and ends with a stop, so it has other laws)."""
    return dataclasses.replace(cfg, refine=dataclasses.replace(cfg.refine, enabled=False))


@pytest.fixture(scope="module")
def shipped():
    """Each shipped scenario with its default-config search path (through the public dispatcher)."""
    out = {}
    for name in SHIPPED:
        sc = load(SCENARIOS / f"{name}.yaml")
        assert sc.planner.algorithm == "hybrid_astar"  # the default, not set by the file
        out[name] = (sc, plan(_map(sc), sc.vehicle, sc.start, sc.goal, _search_only(sc.planner)))
    return out


def _replay_error(p, vehicle) -> float:
    """Largest state difference when plan.u is re-integrated from plan.x[0] at plan.dt."""
    x = p.x[0].copy()
    worst = 0.0
    for k in range(len(p.t) - 1):
        x = hold(x, p.u[k], p.dt, vehicle)
        worst = max(worst, float(np.abs(x - p.x[k + 1]).max()))
    return worst


def assert_plan_is_sound(sc, p, cfg=None):
    """Everything a returned plan must satisfy, whatever the problem."""
    cfg = cfg or sc.planner
    v = sc.vehicle
    assert p.stats.reason == "found" and p.stats.algorithm == "hybrid_astar"
    n = len(p.t)
    assert p.x.shape == (n, 4) and p.u.shape == (n, 2) and p.gear.shape == (n,)
    np.testing.assert_allclose(p.x[0], state_from_trailer(sc.start.x, sc.start.y, sc.start.yaw, sc.start.hitch, v),
                               atol=1e-12)
    assert p.dt == pytest.approx(cfg.sample_dt)
    np.testing.assert_allclose(p.t, np.arange(n) * p.dt, atol=1e-9)
    assert p.u[-1, 0] == 0.0 and p.gear[-1] == 0
    np.testing.assert_array_equal(p.gear[:-1], np.sign(p.u[:-1, 0]))  # gear marks each sample's direction
    # Hard safety: exact clearance of both bodies, hitch limit and no folding at every sample ...
    footprint = FootprintChecker.build(sc.world, v)
    assert footprint.clearance(p.x).min() >= 0.0
    assert np.all(np.abs(p.x[:, 2] - p.x[:, 3]) <= v.max_hitch)
    assert not self_overlap(p.x, v).any()
    # ... and between samples, at the planner's own re-check step and at a finer one.
    safety = SafetyChecker.build(_map(sc, cfg), cfg)
    assert safety.recheck(p.x, p.u, p.dt, cfg.recheck_substeps)
    assert safety.recheck(p.x, p.u, p.dt, 20)
    # Inputs within the actuator's steering and speed limits.
    assert np.all(np.abs(p.u[:, 1]) <= v.max_steer + 1e-12)
    assert np.all(np.abs(p.u[:, 0]) <= v.max_speed)  # measured at most 1.11 m/s against 1.5
    # The plan is what the model does under its own inputs.
    assert _replay_error(p, v) <= 1e-9
    # The trailer ends on the goal, to the precision.
    pos, yaw = goal_errors(p.x[-1], sc.goal, v)
    assert pos <= POS_TOL and yaw <= YAW_TOL


# --- Shipped scenarios ------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenario_plans_soundly(shipped, name):
    sc, p = shipped[name]
    assert_plan_is_sound(sc, p)
    assert p.stats.expansions >= 1 and p.stats.generated >= 1
    assert len(p.explored.collided) == p.stats.generated


@pytest.mark.parametrize("name", SHIPPED)
def test_default_gear_is_reverse_only(shipped, name):
    sc, p = shipped[name]
    assert not sc.planner.allow_forward
    assert np.all(p.gear[:-1] == -1) and np.all(p.u[:-1, 0] < 0.0)


@pytest.mark.parametrize("name", SHIPPED)
def test_returned_path_keeps_the_search_margin(shipped, name):
    """Samples were accepted with the search margin, so they keep it (measured: 1.11 m and 0.35 m)."""
    sc, p = shipped[name]
    footprint = FootprintChecker.build(sc.world, sc.vehicle)
    assert footprint.clearance(p.x).min() >= sc.planner.safety_margin


def test_planning_is_deterministic(shipped):
    for name in SHIPPED:
        sc, first = shipped[name]
        again = plan(_map(sc), sc.vehicle, sc.start, sc.goal, _search_only(sc.planner))
        for field in ("t", "x", "u", "gear"):
            np.testing.assert_array_equal(getattr(again, field), getattr(first, field), err_msg=field)
        for field in ("trailer_xy", "rear_xy", "collided"):
            np.testing.assert_array_equal(getattr(again.explored, field), getattr(first.explored, field))
        assert (again.stats.expansions, again.stats.generated) == (first.stats.expansions, first.stats.generated)


# --- Goal connections -------------------------------------------------------------------------------------

@pytest.mark.parametrize("every, calls", [(1, 6), (2, 3), (4, 2)])
def test_shot_every_sets_how_often_the_search_tries_a_goal_connection(monkeypatch, every, calls):
    """Outside shot_radius the search shoots at expansions 1, 1 + N, 1 + 2N, ...; with N = 1 at every one
    (the old ``expansions % shot_every == 1`` never fired for 1). A spy that never connects counts them."""
    import stack.planning.hybrid_astar as hybrid

    tried = []

    def never(x0, *args, **kwargs):
        tried.append(np.array(x0))
        return None

    monkeypatch.setattr(hybrid, "goal_shot", never)
    sc = load(SCENARIOS / "perpendicular.yaml")
    with pytest.raises(PlanningFailed) as e:
        _plan(sc, shot_every=every, shot_radius=0.0, max_expansions=6)
    assert e.value.reason == "budget" and e.value.stats.expansions == 6
    assert len(tried) == calls


def test_shot_every_one_connects_at_the_first_expansion():
    """With shot_radius 0 only shot_every can fire. From a start in the aisle 19 m from the bay (a start of
    bench/planner.py's grid) the start's own connection succeeds, so the plan is that connection alone."""
    sc = load(SCENARIOS / "perpendicular.yaml")
    sc = dataclasses.replace(sc, start=StartPose(17.0, 3.5, 0.0, 0.0))
    cfg = dataclasses.replace(sc.planner, shot_every=1, shot_radius=0.0)
    p = plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, sc.goal, cfg)
    assert_plan_is_sound(sc, p, cfg)
    assert p.stats.expansions == 1 and p.stats.generated == 1  # the start's connection, nothing else


# --- Narrow bays ------------------------------------------------------------------------------------------

def _perpendicular_with_bay(width: float):
    """The shipped perpendicular scenario with both neighbouring cars moved inwards to leave ``width``."""
    data = yaml.safe_load((SCENARIOS / "perpendicular.yaml").read_text())
    left, right = data["map"]["obstacles"][0]["box"], data["map"]["obstacles"][1]["box"]
    assert left[0] < 0 < right[0] and left[4] == right[4] == 90  # the two neighbours, across the row
    half_car = 0.5 * right[3]  # the boxes are turned 90 deg, so their 'width' runs along x
    left[0], right[0] = -(0.5 * width + half_car), 0.5 * width + half_car
    sc = parse(data, "<narrowed perpendicular>", "narrow_bay")
    gap = sc.world.obstacles[1][:, 0].min() - sc.world.obstacles[0][:, 0].max()
    assert gap == pytest.approx(width, abs=1e-9)
    return sc


# Measured with the default config and max_expansions 3000: found at 5.8 (shipped), 4.8, 3.8, 3.0, 2.6,
# 2.4, 2.3, 2.2 and 2.15 m (2.15 m: 1655 expansions), budget exhausted at 2.1 m and below (the trailer is
# 2.0 m wide). The regression keeps 0.25 m of margin: every width down to 2.4 m must plan, within 3000
# expansions (the widths down to 2.4 m took at most 1134).
NARROW_BAYS = (4.8, 3.8, 3.0, 2.6, 2.4)


@pytest.mark.parametrize("width", NARROW_BAYS)
def test_narrow_bay_stays_reachable(width):
    sc = _perpendicular_with_bay(width)
    # The node budget is the limit under test; the time budget is lifted so that a loaded machine (these
    # take up to ~30 s here) cannot turn the result into a timing test.
    cfg = dataclasses.replace(sc.planner, max_expansions=3000, time_budget=600.0)
    p = plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, sc.goal, cfg)
    assert_plan_is_sound(sc, p, cfg)


# --- Typed failures ---------------------------------------------------------------------------------------

def test_walled_off_goal_is_unreachable_before_any_expansion():
    sc = load(DATA / "walled_off.yaml")
    with pytest.raises(PlanningFailed) as e:
        _plan(sc)
    # The obstacle-aware 2-D cost-to-go is infinite at the start, so no search is needed (measured: 0).
    assert e.value.reason == "unreachable"
    assert e.value.stats.expansions <= 10


def test_exhausted_search_is_unreachable():
    """Reverse-only in a dead-end corridor with the goal ahead: the closed set runs out (measured: 41)."""
    sc = load(DATA / "short_corridor.yaml")
    with pytest.raises(PlanningFailed) as e:
        _plan(sc, max_expansions=2000)
    assert e.value.reason == "unreachable"
    assert 0 < e.value.stats.expansions < 200


def test_tiny_node_budget_fails_with_budget():
    sc = load(SCENARIOS / "perpendicular.yaml")
    with pytest.raises(PlanningFailed) as e:
        _plan(sc, max_expansions=5)
    assert e.value.reason == "budget" and e.value.stats.expansions == 5
    assert len(e.value.explored.collided) == e.value.stats.generated > 0  # what was explored comes back


def test_time_budget_fails_with_budget_on_an_injected_clock():
    """Time only enters through ``clock``: a fake one that advances 1 s per reading, no real timing."""
    sc = load(SCENARIOS / "perpendicular.yaml")
    ticks = itertools.count()
    cfg = dataclasses.replace(sc.planner, time_budget=5.0)
    with pytest.raises(PlanningFailed) as e:
        plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, sc.goal, cfg, clock=lambda: float(next(ticks)))
    assert e.value.reason == "budget"
    assert e.value.stats.expansions <= 5  # well below the node budget: the clock stopped it
    assert e.value.stats.planning_time_s > 5.0


@pytest.mark.parametrize("start", [
    StartPose(4.0, -5.0, math.pi / 2, 0.0),  # on the parked right neighbour
    StartPose(12.0, 4.0, 0.0, math.radians(65.0)),  # hitch beyond max_hitch (60 deg)
    StartPose(12.0, 4.0, 0.0, math.radians(57.0)),  # within max_hitch but the bodies overlap (from 55.5 deg)
    StartPose(29.0, 4.0, 0.0, 0.0),  # the car's nose past the map edge
], ids=["on_car", "hitch_limit", "folded", "off_edge"])
def test_start_in_collision(start):
    sc = load(SCENARIOS / "perpendicular.yaml")
    with pytest.raises(PlanningFailed) as e:
        plan_hybrid_astar(_map(sc), sc.vehicle, start, sc.goal, sc.planner)
    assert e.value.reason == "start_in_collision" and e.value.stats.expansions == 0


@pytest.mark.parametrize("goal", [
    Goal(4.0, -5.6, math.pi / 2),  # in the parked right neighbour
    Goal(2.0, -5.6, math.pi / 2),  # half in it
    Goal(0.0, -7.5, math.pi / 2),  # trailer rear past the map edge
], ids=["in_car", "half_in_car", "off_edge"])
def test_goal_in_collision(goal):
    sc = load(SCENARIOS / "perpendicular.yaml")
    with pytest.raises(PlanningFailed) as e:
        plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, goal, sc.planner)
    assert e.value.reason == "goal_in_collision" and e.value.stats.expansions == 0


# --- Forward gear -----------------------------------------------------------------------------------------

def _gear_changes(p) -> int:
    g = p.gear[p.gear != 0]
    return int(np.count_nonzero(g[1:] != g[:-1]))


def assert_stops_at_every_gear_change(p, vehicle) -> None:
    """Between legs the rig rests, long enough for the wheels to turn to the next leg's angle at the rate limit."""
    k = np.flatnonzero(p.gear != 0)
    for a, b in zip(k[:-1], k[1:]):
        if p.gear[a] != p.gear[b]:
            assert b - a >= 2, f"no stop between samples {a} and {b}"
            rest = p.u[a + 1:b]
            assert np.all(rest[:, 0] == 0.0) and np.ptp(p.x[a + 1:b + 1], axis=0).max() < 1e-12
            assert (b - a - 1) * p.dt * vehicle.max_steer_rate >= abs(p.u[b, 1] - p.u[a, 1]) - 1e-9


def test_forward_gear_reaches_a_goal_ahead():
    """The goal lies ahead in a dead end: reverse-only fails, allow_forward pulls up and reverses back."""
    sc = load(DATA / "short_corridor.yaml")
    with pytest.raises(PlanningFailed):
        _plan(sc, max_expansions=2000)
    cfg = dataclasses.replace(sc.planner, allow_forward=True, max_expansions=2000)  # measured: 425 expansions
    p = plan_hybrid_astar(_map(sc), sc.vehicle, sc.start, sc.goal, cfg)
    assert_plan_is_sound(sc, p, cfg)
    assert set(np.unique(p.gear[:-1])) == {-1, 0, 1}
    assert p.gear[0] == 1 and p.gear[-2] == -1  # out forward, back in reverse
    assert _gear_changes(p) == 1
    assert np.all(p.u[p.gear == 1, 0] > 0.0) and np.all(p.u[p.gear == -1, 0] < 0.0)
    assert_stops_at_every_gear_change(p, sc.vehicle)


def test_start_facing_away_from_the_bay_fails_reverse_only():
    sc = load(SCENARIOS / "perpendicular.yaml")
    away = dataclasses.replace(sc.start, yaw=math.pi)
    with pytest.raises(PlanningFailed) as e:
        plan_hybrid_astar(_map(sc), sc.vehicle, away, sc.goal, dataclasses.replace(sc.planner, max_expansions=300))
    assert e.value.reason in ("budget", "unreachable")


def test_start_facing_away_from_the_bay_succeeds_with_forward_gear():
    """Pull forward past the bay, stop, reverse the trailer in: the Reeds-Shepp cost-to-go at the goal connections'
    radius finds it in 1107 expansions (measured; 'budget' after 20000 with the distance-and-heading bound)."""
    sc = load(SCENARIOS / "perpendicular.yaml")
    away = dataclasses.replace(sc.start, yaw=math.pi)
    cfg = dataclasses.replace(sc.planner, allow_forward=True, max_expansions=2000)
    p = plan_hybrid_astar(_map(sc), sc.vehicle, away, sc.goal, cfg)
    sc_away = dataclasses.replace(sc, start=away)
    assert_plan_is_sound(sc_away, p, cfg)
    assert set(np.unique(p.gear[:-1])) == {-1, 0, 1} and _gear_changes(p) >= 1
    assert p.gear[0] == 1 and p.gear[-2] == -1  # it starts forward, as it must, and backs into the bay
    assert_stops_at_every_gear_change(p, sc.vehicle)


def test_a_reverse_search_held_in_a_basin_plans_under_the_second_opinion(monkeypatch):
    """A 3.5 m trailer from a kerbside start: under the reverse Dubins bound alone the search runs out of budget;
    paused for a second opinion under the Reeds-Shepp bound of the search with both gears, it plans, still in
    reverse only."""
    import stack.planning.hybrid_astar as hybrid_astar

    sc = load(SCENARIOS / "parallel.yaml")
    rig = dataclasses.replace(sc.vehicle, trailer_wheelbase=3.5)
    world = MapContext.build(sc.world, rig, clearance_cap(rig, sc.planner))
    start = StartPose(12.0, 5.8, math.radians(-5.0), 0.0)
    cfg = dataclasses.replace(sc.planner, allow_forward=False, max_expansions=4000, time_budget=600.0,
                              refine=dataclasses.replace(sc.planner.refine, enabled=False))
    found = plan_hybrid_astar(world, rig, start, sc.goal, cfg)
    assert hybrid_astar.SECOND_OPINION_AFTER < found.stats.expansions < cfg.max_expansions
    assert np.all(found.u[:-1, 0] <= 0.0)  # reverse only
    monkeypatch.setattr(hybrid_astar, "SECOND_OPINION_AFTER", cfg.max_expansions)
    with pytest.raises(PlanningFailed) as failed:
        plan_hybrid_astar(world, rig, start, sc.goal, cfg)
    assert failed.value.stats.reason == "budget" and failed.value.stats.expansions == cfg.max_expansions


def test_a_second_opinion_that_does_not_plan_lets_the_first_search_go_on_where_it_stopped(monkeypatch):
    import stack.planning.hybrid_astar as hybrid_astar

    sc = load(SCENARIOS / "perpendicular.yaml")
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    cfg = dataclasses.replace(sc.planner, allow_forward=False, time_budget=600.0,
                              refine=dataclasses.replace(sc.planner.refine, enabled=False))
    alone = plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, cfg)
    assert alone.stats.expansions > 3
    monkeypatch.setattr(hybrid_astar, "SECOND_OPINION_AFTER", 2)
    monkeypatch.setattr(hybrid_astar, "SECOND_OPINION_SPAN", 1)  # too short to plan: the first search goes on
    paused = plan_hybrid_astar(world, sc.vehicle, sc.start, sc.goal, cfg)
    np.testing.assert_array_equal(paused.x, alone.x)
    assert paused.stats.expansions == alone.stats.expansions + 1  # the second opinion's one expansion counted
