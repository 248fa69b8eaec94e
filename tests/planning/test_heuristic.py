"""Cost-to-go (stack.planning.heuristic): the obstacle-aware Dijkstra part and the reverse-Dubins pose bound."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from stack.core.angles import wrap_angle

from stack.core.cells import cell_lookup
from stack.core.config import Goal, GoalTolerance, PlannerConfig, StartPose
from stack.core.geometry import box_polygon
from stack.core.grid import distance_field, rasterise
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.map_context import MapContext
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.curve_length import CurveLength
from stack.planning.dubins import dubins_paths
from stack.planning.heuristic import (
    Heuristic,
    build_heuristic,
    grid_dijkstra,
    prune_radius,
    trailer_inscribed_radius,
)
from stack.planning.hybrid_astar import plan_hybrid_astar
from stack.planning.safety import SafetyChecker
from stack.scenario import load

DATA = Path(__file__).resolve().parents[1] / "data" / "planning"
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"
P = VehicleParams()
R_MIN = P.trailer_wheelbase / math.tan(P.max_virtual_steer)  # what the planner passes as min_radius
CLEARANCE = 0.9  # [m], an axle clearance like the planner's (0.9 of the trailer half width)

# A 20 x 20 m room with a 12 m wall in the middle; the goal sits on a cell centre left of the wall.
WALL = box_polygon(10.0, 10.0, 0.6, 12.0, 0.0)  # x 9.7..10.3, y 4..16
GOAL = (5.05, 10.05, 0.0)
BEHIND = (15.05, 10.05)  # right of the wall, straight across from the goal


@pytest.fixture(scope="module")
def walled():
    world = World.build((0.0, 0.0, 20.0, 20.0), [WALL], 0.1)
    field = distance_field(rasterise(world))
    return world, field, build_heuristic(field, GOAL, CLEARANCE, R_MIN, reverse_only=True)


def _cell_centres(h: Heuristic):
    ny, nx = h.cost2d.shape
    xs = h.origin[0] + (np.arange(nx) + 0.5) * h.resolution
    ys = h.origin[1] + (np.arange(ny) + 0.5) * h.resolution
    return np.meshgrid(xs, ys)


def test_grid_dijkstra_closed_form():
    free = np.ones((3, 5), dtype=bool)
    d = grid_dijkstra(free, (1, 2), 0.5)
    assert d[1, 2] == 0.0
    assert d[1, 0] == pytest.approx(1.0) and d[0, 2] == pytest.approx(0.5)
    assert d[0, 0] == pytest.approx(0.5 * (1 + math.sqrt(2)))  # one diagonal and one straight move
    blocked = free.copy()
    blocked[:, 3] = False  # a full-height wall: the right column is cut off
    d = grid_dijkstra(blocked, (1, 2), 0.5)
    assert np.all(np.isinf(d[:, 3:])) and np.all(np.isfinite(d[:, :3]))


def test_dijkstra_is_the_octile_distance_within_its_known_bounds_of_euclid(walled):
    _, _, h = walled
    cx, cy = _cell_centres(h)
    finite = np.isfinite(h.cost2d)
    assert finite.mean() > 0.5  # most of the room is reachable
    euclid = np.hypot(cx - GOAL[0], cy - GOAL[1])
    res = h.resolution
    # Never shorter than the straight line, less the goal's offset from its cell centre ...
    assert np.all(h.cost2d[finite] >= euclid[finite] - res / math.sqrt(2) - 1e-9)
    # ... and in the open part of the room, left of the wall, at most the octile factor above it.
    open_left = finite & (cx < 8.5) & (cx > 1.0) & (cy > 1.0) & (cy < 19.0)
    octile = 1.0 / math.cos(math.radians(22.5))
    assert np.all(h.cost2d[open_left] <= octile * euclid[open_left] + res + 1e-9)
    assert np.max(h.cost2d[open_left] / np.maximum(euclid[open_left], 1.0)) > 1.05  # it is octile, not Euclid


def test_dijkstra_is_inf_inside_walls_and_near_them(walled):
    world, field, h = walled
    cx, cy = _cell_centres(h)
    inside = (cx > 9.7) & (cx < 10.3) & (cy > 4.0) & (cy < 16.0)
    assert inside.sum() > 100 and np.all(np.isinf(h.cost2d[inside]))
    too_close = field.distance < CLEARANCE
    too_close[np.floor(GOAL[1] / 0.1).astype(int), np.floor(GOAL[0] / 0.1).astype(int)] = False  # the seeded goal
    assert np.all(np.isinf(h.cost2d[too_close]))
    # Through the call interface: inside the wall and off the map are infinite, the goal itself is 0.
    pts = np.array([[10.0, 10.0], [10.1, 5.0], [-1.0, 3.0], [25.0, 10.0]])
    assert np.all(np.isinf(h(pts, np.zeros(len(pts)))))
    assert h(np.array([GOAL[:2]]), np.array([GOAL[2]]))[0] == pytest.approx(0.0, abs=1e-9)


def test_dijkstra_finds_the_way_around_a_wall(walled):
    _, _, h = walled
    ix, iy = int(BEHIND[0] / 0.1), int(BEHIND[1] / 0.1)
    cost = h.cost2d[iy, ix]
    euclid = math.hypot(BEHIND[0] - GOAL[0], BEHIND[1] - GOAL[1])
    assert math.isfinite(cost)
    # Any path crossing x = 10 with the clearance kept passes y >= 16 + 0.9 (or <= 4 - 0.9; symmetric),
    # so it is at least as long as the two legs via (10, 16.9) (less 0.15 m of grid slack) ...
    lower = 2.0 * math.hypot(10.0 - GOAL[0], 16.9 - 0.15 - GOAL[1])
    # ... and the true detour (tangent to the rounded wall end, about 17.15 m) as an 8-connected staircase
    # measured 18.70 m: 8.2 % octile excess plus the stairs round the corner. The upper bound 19.5 m keeps
    # 0.8 m of margin and still rejects a 4-connected (Manhattan, 23.6 m) or otherwise wandering answer.
    upper = 19.5
    assert cost > euclid + 6.0
    assert lower <= cost <= upper, (lower, cost, upper)


def test_dijkstra_on_the_perpendicular_scenario():
    sc = load(SCENARIOS / "perpendicular.yaml")
    field = distance_field(rasterise(sc.world))
    g = (sc.goal.x, sc.goal.y, sc.goal.yaw)
    h = build_heuristic(field, g, prune_radius(sc.vehicle, sc.planner, field.resolution), R_MIN, True)
    start_xy = np.array([[sc.start.x, sc.start.y]])
    assert math.isfinite(h.cost2d[int((sc.start.y + 8.0) / 0.1), int((sc.start.x + 12.0) / 0.1)])
    assert np.isfinite(h(start_xy, np.array([sc.start.yaw]))[0])
    # Inside the parked neighbour the trailer axle can never be.
    assert np.isinf(h(np.array([[4.0, -5.0]]), np.array([math.pi / 2]))[0])


def test_pose_bound_with_both_gears_is_reeds_shepp_between_the_simple_bounds_and_the_reverse_dubins_length():
    g = (5.0, 5.0, 0.3)
    both = Heuristic((-50.0, -50.0), 1.0, np.zeros((100, 100)), g, pose_bound=CurveLength(R_MIN, True))
    rng = np.random.default_rng(11)
    xy = rng.uniform(-15, 15, (200, 2))
    yaw = rng.uniform(-math.pi, math.pi, 200)
    out = both(xy, yaw)
    # Any path turns through the heading change at no more than 1 / R_MIN and covers the distance.
    simple = np.maximum(np.hypot(xy[:, 0] - g[0], xy[:, 1] - g[1]), R_MIN * np.abs(wrap_angle(yaw - g[2])))
    assert np.all(out >= simple - 1e-9)
    # Reverse-only paths are among those Reeds-Shepp picks from, so it is never longer, and often much shorter.
    reverse = CurveLength(R_MIN, False).lengths(xy[:, 0], xy[:, 1], yaw + math.pi, (g[0], g[1], g[2] + math.pi))
    assert np.all(out <= reverse + 1e-9)
    assert np.mean(out < 0.8 * reverse) > 0.3
    # Straight ahead of or behind the goal on its heading: the distance exactly.
    line = np.array([[g[0] + d * math.cos(g[2]), g[1] + d * math.sin(g[2])] for d in (-4.0, 6.0)])
    np.testing.assert_allclose(both(line, np.full(2, g[2])), [4.0, 6.0], rtol=1e-9)


def test_reverse_pose_bound_is_the_reverse_dubins_length():
    g = (2.0, -1.0, 0.7)
    h = Heuristic((-50.0, -50.0), 1.0, np.zeros((100, 100)), g, pose_bound=CurveLength(R_MIN, False))
    rng = np.random.default_rng(3)
    xy = rng.uniform(-15, 15, (50, 2))
    yaw = rng.uniform(-math.pi, math.pi, 50)
    want = [dubins_paths((x, y, a + math.pi), (g[0], g[1], g[2] + math.pi), R_MIN)[0].length
            for (x, y), a in zip(xy, yaw)]
    np.testing.assert_allclose(h(xy, yaw), want, rtol=1e-12)
    # Reversing a trailer that points away from the goal's travel needs more than the distance.
    behind = h(np.array([[g[0] - 3 * math.cos(g[2]), g[1] - 3 * math.sin(g[2])]]), np.array([g[2]]))[0]
    assert behind > 3.0 + math.pi * R_MIN  # it must loop round


# --- The pose bound against planned reverse paths in open space ----------------------------------------

OPEN_STARTS = [(10.0, 8.0, 0.0, 0.0), (-8.0, 10.0, 180.0, 0.0), (-6.0, -10.0, -90.0, 0.0), (0.0, 15.0, 120.0, -20.0)]
# Measured over these four plans: the pose bound exceeded the remaining trailer travel by at most
# 0.041 m (0.27 %): the executed trailer curvature reaches 1.063 / R_MIN because the virtual steer drifts
# within each held sample, so the bound is tight but not exact. The assertion allows 0.5 % + 1 mm.
POSE_BOUND_SLACK = 0.005


@pytest.fixture(scope="module")
def open_plans():
    sc = load(DATA / "open_space.yaml")
    cfg = dataclasses.replace(sc.planner, max_expansions=400)
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, cfg))
    out = []
    for x, y, yaw, hitch in OPEN_STARTS:
        start = StartPose(x, y, math.radians(yaw), math.radians(hitch))
        out.append(plan_hybrid_astar(world, sc.vehicle, start, sc.goal, cfg))
    return sc, out


def _remaining_trailer_travel(plan, p):
    tr = trailer_axle(plan.x, p)
    seg = np.hypot(*np.diff(tr, axis=0).T)
    return tr, np.concatenate((np.cumsum(seg[::-1])[::-1], [0.0]))


def test_reverse_dubins_bound_never_exceeds_a_feasible_reverse_path(open_plans):
    sc, plans = open_plans
    for plan in plans:
        assert np.all(plan.gear[:-1] == -1)
        tr, remaining = _remaining_trailer_travel(plan, sc.vehicle)
        # The bound towards where the path really ends, so the path is an exact feasible reverse connection.
        end = (float(tr[-1, 0]), float(tr[-1, 1]), float(plan.x[-1, 3]))
        pose = Heuristic((-30.0, -30.0), 0.1, np.zeros((600, 600)), end, pose_bound=CurveLength(R_MIN, False))
        h = pose(tr, plan.x[:, 3])
        assert np.all(h <= remaining * (1.0 + POSE_BOUND_SLACK) + 1e-3), (h - remaining).max()
        assert h[0] >= 0.7 * remaining[0]  # and it is a useful bound, not a trivially small one


def test_combined_heuristic_overestimates_by_no_more_than_the_octile_factor_in_open_space(open_plans):
    sc, plans = open_plans
    field = distance_field(rasterise(sc.world))
    clearance = prune_radius(sc.vehicle, sc.planner, field.resolution)
    for plan in plans:
        tr, remaining = _remaining_trailer_travel(plan, sc.vehicle)
        end = (float(tr[-1, 0]), float(tr[-1, 1]), float(plan.x[-1, 3]))
        h = build_heuristic(field, end, clearance, R_MIN, reverse_only=True)(tr, plan.x[:, 3])
        # Allow the pose-bound slack, the octile grid's 8 % and one cell diagonal for the cell-centre evaluation.
        octile = 1.0 / math.cos(math.radians(22.5))
        assert np.all(h <= remaining * max(1.0 + POSE_BOUND_SLACK, octile) + math.sqrt(2) * 0.1), \
            (h - remaining).max()


# --- The prune radius: from the trailer's inscribed radius, never dropping a state the search accepts ------

SHORT_REAR = VehicleParams(trailer_rear=0.3)  # the trailer's rear face 0.3 m behind its axle


def test_inscribed_radius_is_the_largest_disc_about_the_axle_inside_the_trailer():
    assert trailer_inscribed_radius(P) == pytest.approx(1.0)  # half width 1.0, rear 1.0, front 2.0
    assert trailer_inscribed_radius(SHORT_REAR) == pytest.approx(0.3)
    assert trailer_inscribed_radius(VehicleParams(trailer_width=1.2)) == pytest.approx(0.6)
    assert trailer_inscribed_radius(VehicleParams(trailer_front=0.5)) == pytest.approx(0.5)


@pytest.mark.parametrize("name", ["perpendicular", "parallel"])
def test_default_rig_keeps_the_same_cells_as_the_old_half_width_radius(name):
    """0.9 of the 1.0 m radius, capped at r + margin - (1/2 + 1/sqrt 2) * 0.1 m = 0.8993 m: on a 0.1 m grid
    the field takes no value in [0.8993, 0.9), so the passable cells (and every plan) are today's."""
    sc = load(SCENARIOS / f"{name}.yaml")
    field = distance_field(rasterise(sc.world))
    r = prune_radius(sc.vehicle, sc.planner, field.resolution)
    assert 0.899 < r <= 0.9
    np.testing.assert_array_equal(field.distance >= r, field.distance >= 0.9 * 0.5 * sc.vehicle.trailer_width)


def test_prune_radius_is_the_fraction_of_r_where_the_grid_allows_it():
    cfg = PlannerConfig()
    assert prune_radius(P, cfg, 0.01) == pytest.approx(0.9)  # fine grid: 0.9 * 1.0 m
    assert prune_radius(SHORT_REAR, cfg, 0.01) == pytest.approx(0.27)
    assert prune_radius(SHORT_REAR, cfg, 0.1) == pytest.approx(0.32 - 0.05 - 0.1 / math.sqrt(2))
    assert prune_radius(SHORT_REAR, dataclasses.replace(cfg, heuristic_clearance=0.0), 0.1) == 0.0
    assert prune_radius(SHORT_REAR, cfg, 0.5) == 0.0  # a grid coarser than the trailer: prune nothing


@pytest.mark.parametrize("p", [P, SHORT_REAR, VehicleParams(trailer_width=1.4, trailer_rear=0.5)],
                         ids=["default", "short_rear", "narrow"])
@pytest.mark.parametrize("resolution", [0.1, 0.25])
def test_no_state_the_safety_checks_accept_lies_in_a_pruned_cell(p, resolution):
    """Random boxes and random rig states: wherever the search's safety checks accept a state, the 2-D
    heuristic's field at its trailer axle's cell is at least the prune radius."""
    rng = np.random.default_rng(7)
    boxes = [box_polygon(*rng.uniform(2.0, 18.0, 2), *rng.uniform(0.3, 3.0, 2), rng.uniform(0, math.pi))
             for _ in range(8)]
    world = World.build((0.0, 0.0, 20.0, 20.0), boxes, resolution)
    cfg = PlannerConfig()
    safety = SafetyChecker.build(MapContext.build(world, p, clearance_cap(p, cfg)), cfg)
    n = 20000
    axle = rng.uniform(0.0, 20.0, (n, 2))
    yaw, hitch = rng.uniform(-math.pi, math.pi, n), rng.uniform(-0.6, 0.6, n)
    x = np.stack([state_from_trailer(*a, y, h, p) for a, y, h in zip(axle, yaw, hitch)])
    ok = safety.safe(x[:, None])
    assert ok.sum() > 500
    field = distance_field(rasterise(world))
    at_axle = cell_lookup(field.distance, field.origin, field.resolution, axle[ok], -np.inf)
    assert at_axle.min() >= prune_radius(p, cfg, resolution)
    if p is SHORT_REAR:  # the old radius, 0.9 of the half width, drops some of them
        assert (at_axle < cfg.heuristic_clearance * 0.5 * p.trailer_width).any()


def _wall_behind_the_bay():
    """An open lot whose lower map edge is 0.5 m behind the goal's trailer axle; the goal faces away from it."""
    world = World.build((-15.0, -0.5, 15.0, 20.0), [], 0.1)
    goal = Goal(0.0, 0.0, math.pi / 2, GoalTolerance(0.3, math.radians(5.0)))
    return world, goal, StartPose(0.0, 8.0, math.pi / 2, 0.0)


def test_short_rear_trailer_plans_back_to_a_wall_the_old_radius_walled_off():
    """The short trailer's rear face stops 0.2 m from the wall behind it: a feasible goal closer to the wall
    than half the trailer's width. The old radius (0.9 m) cut the goal's cell off from the lot, an infinite
    cost-to-go at the start and so 'unreachable'; the inscribed radius (0.3 m) keeps the way open."""
    world, goal, start = _wall_behind_the_bay()
    p, cfg = SHORT_REAR, PlannerConfig()
    field = distance_field(rasterise(world))
    pose = (goal.x, goal.y, goal.yaw)
    r_min = p.trailer_wheelbase / math.tan(p.max_virtual_steer)
    starts = np.array([[start.x, start.y]]), np.array([start.yaw])
    old = build_heuristic(field, pose, cfg.heuristic_clearance * 0.5 * p.trailer_width, r_min, True)
    new = build_heuristic(field, pose, prune_radius(p, cfg, field.resolution), r_min, True)
    assert np.isinf(old(*starts)[0]) and np.isfinite(new(*starts)[0])
    plan = plan_hybrid_astar(MapContext.build(world, p, clearance_cap(p, cfg)), p, start, goal, cfg)
    assert plan.stats.reason == "found"
    final = plan.x[-1]
    assert float(trailer_axle(final, p)[1]) == pytest.approx(0.0, abs=0.1)
    clearance = MapContext.build(world, p, clearance_cap(p, cfg)).checker.clearance(plan.x)
    assert clearance.min() >= cfg.safety_margin and clearance[-1] < 0.5 * p.trailer_width


def test_the_length_of_one_pose_is_that_of_the_array_form():
    for both in (False, True):
        curve = CurveLength(R_MIN, both)
        rng = np.random.default_rng(4)
        poses = rng.uniform([-10, -10, -math.pi], [10, 10, math.pi], (30, 3))
        goal = (1.0, 2.0, 0.4)
        np.testing.assert_array_equal([curve.length(*pose, goal) for pose in poses],
                                      curve.lengths(poses[:, 0], poses[:, 1], poses[:, 2], goal))
