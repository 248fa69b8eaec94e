"""The optimisers' clearance model is each body's exact clearance: within 1 cm of the exact polygon clearance that
the plant and the metrics use, at the ends and corners as well as the sides, on polygon maps and image maps."""

from __future__ import annotations

from pathlib import Path

import casadi as ca
import numpy as np
import pytest

from stack.core.config import ControllerConfig, RefineConfig
from stack.core.footprint import body_polygons
from stack.core.obstacle_index import ObstacleIndex
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.optim.blocks import soft_min_np
from stack.optim.blocks import rig_values
from stack.optim.exact_clearance import ExactTerms, StageTerms, TermCounts, rows_function
from stack.scenario import load

P = VehicleParams()
SCENARIOS = Path(__file__).resolve().parents[2] / "scenarios"


def _cluttered(seed: int) -> World:
    """Boxes at every angle and convex polygons of three to six vertices, some overlapping, some at the edge."""
    rng = np.random.default_rng(seed)
    obstacles = []
    for _ in range(40):
        c, (length, width), a = rng.uniform(-10, 10, 2), rng.uniform(0.2, 4.0, 2), rng.uniform(0, np.pi)
        rot = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
        obstacles.append(np.array([[1, 1], [-1, 1], [-1, -1], [1, -1]]) * [length / 2, width / 2] @ rot.T + c)
    for _ in range(20):
        c, k, r = rng.uniform(-10, 10, 2), rng.integers(3, 7), rng.uniform(0.2, 1.5)
        ang = np.sort(rng.uniform(0, 2 * np.pi, k))
        obstacles.append(c + r * np.column_stack((np.cos(ang), np.sin(ang))))
    return World.build((-14, -14, 14, 14), obstacles)


def _poses(world: World, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    x0, y0, x1, y1 = world.bounds
    x = np.column_stack((rng.uniform(x0, x1, n), rng.uniform(y0, y1, n), rng.uniform(-np.pi, np.pi, n)))
    return np.column_stack((x, x[:, 2] + rng.uniform(-0.9, 0.9, n)))


def _worlds():
    yield "cluttered", _cluttered(0)
    yield "image map (car_park)", load(SCENARIOS / "car_park.yaml").world
    yield "kerbside (parallel)", load(SCENARIOS / "parallel.yaml").world


@pytest.mark.parametrize("name,world", list(_worlds()), ids=lambda v: v if isinstance(v, str) else "")
@pytest.mark.parametrize("counts,sharpness", [(TermCounts(points=RefineConfig().clearance_points),
                                                RefineConfig().clearance_sharpness),
                                               (TermCounts(points=ControllerConfig().clearance_points),
                                                ControllerConfig().clearance_sharpness),
                                               (TermCounts(2, 6), RefineConfig().clearance_sharpness)],
                         ids=["refinement", "tracker", "two-per-corner"])
def test_the_rows_are_within_1_cm_below_the_exact_clearance_of_each_body(name, world, counts, sharpness):
    """At the defaults of both optimisers (their terms and soft-min sharpness)."""
    terms = ExactTerms(ObstacleIndex.build(world), P, counts, sharpness)
    x = _poses(world, 20000, 1)
    exact = FootprintChecker.build(world, P).polygon_clearance(body_polygons(x, P))  # [N, 2]
    found = terms.at(x)
    near = (exact >= 0.0) & (exact < terms.index.reach)
    assert near.sum() > 2000, "the poses must reach near the obstacles"
    # The smallest term is the exact clearance ...
    assert np.abs(found.least - exact)[near].max() < 1e-9
    # ... and the soft-min row reads at most 1 cm low, never high.
    error = found.rows - exact
    assert error[near].max() <= 1e-9
    assert error[near].min() >= -0.01, (name, error[near].min())
    # Beyond reach nothing is a term, and the row says "at least about reach".
    far = exact >= terms.index.reach + 0.05
    assert (found.rows[far] >= terms.index.reach - np.log(4 * counts.features + counts.points) / sharpness).all()


def test_overlapping_bodies_read_negative():
    """All but a body lying across a thin obstacle with no corner in it and no vertex of it inside the body (see
    the module docstring of stack.optim.exact_clearance): 3 % of the overlapping poses here."""
    world = _cluttered(2)
    terms = ExactTerms(ObstacleIndex.build(world), P, TermCounts(2, 6), 150.0)
    x = _poses(world, 5000, 3)
    exact = FootprintChecker.build(world, P).polygon_clearance(body_polygons(x, P))
    found = terms.at(x)
    assert (found.least[exact < -0.02] < 0.0).mean() > 0.97


def test_the_symbolic_rows_are_the_numeric_rows_at_the_terms_and_promise_nothing_beyond_the_map():
    world = _cluttered(4)
    counts = TermCounts(2, 6)
    terms = ExactTerms(ObstacleIndex.build(world), P, counts, 150.0)
    rig = rig_values(P)
    f = rows_function(counts, 150.0)
    shifted = rows_function(counts, 150.0, shifted=True)
    x = _poses(world, 300, 5)
    found = terms.at(x)
    for i in range(0, 300, 7):
        got = np.asarray(f(x[i], found.corners[i].T, found.points[i].T, rig)).ravel()
        np.testing.assert_allclose(got, found.rows[i], atol=1e-12)
        again = np.asarray(shifted(x[i], found.corners[i].T, found.points[i].T, found.least[i], rig)).ravel()
        np.testing.assert_allclose(again, found.rows[i], atol=1e-12)
    # Moved by up to 0.3 m and 5 deg, the terms found at x (the optimiser's view between two linearisations) never
    # promise more than the map has, up to the rows' soft-min rounding, except where a new obstacle came in reach.
    rng = np.random.default_rng(6)
    moved = x + rng.uniform(-1, 1, x.shape) * [0.3, 0.3, 0.09, 0.09]
    seen = terms.rows(moved, found)
    truth = FootprintChecker.build(world, P).polygon_clearance(body_polygons(moved, P))
    close = (truth >= 0.0) & (truth < 0.5)
    over = seen - truth
    assert np.quantile(over[close], 0.95) <= 0.01, np.quantile(over[close], 0.95)
    # The numpy evaluation of found terms elsewhere is the symbolic one.
    sub = StageTerms(found.corners[:1], found.points[:1], found.rows[:1], found.least[:1])
    np.testing.assert_allclose(terms.rows(moved[:1], sub)[0],
                               np.asarray(f(moved[0], found.corners[0].T, found.points[0].T, rig)).ravel(), atol=1e-12)


def test_its_derivatives_are_finite_on_the_outline_and_at_the_terms():
    world = _cluttered(7)
    counts = TermCounts(1, 4)
    terms = ExactTerms(ObstacleIndex.build(world), P, counts, 150.0)
    x = ca.SX.sym("x", 4)
    c, q = ca.SX.sym("c", 3, counts.corner_slots), ca.SX.sym("q", 2, counts.point_slots)
    rows = rows_function(counts, 150.0)(x, c, q, rig_values(P))
    jac = ca.Function("j", [x, c, q], [ca.jacobian(rows, x), ca.hessian(rows[0] + rows[1], x)[0]])
    for s in _poses(world, 200, 8):
        found = terms.at(s[None])
        j, h = jac(s, found.corners[0].T, found.points[0].T)
        assert np.isfinite(np.asarray(j)).all() and np.isfinite(np.asarray(h)).all()


def test_soft_min_np_is_a_lower_bound_within_log_n_over_k_and_stable_far_from_zero():
    values = np.random.default_rng(9).uniform(-1, 1, (100, 14))
    soft = soft_min_np(values, 40.0)
    assert (soft <= values.min(axis=1) + 1e-12).all()
    assert (soft >= values.min(axis=1) - np.log(14) / 40.0 - 1e-12).all()
    np.testing.assert_allclose(soft_min_np(values + 1e3, 40.0), soft + 1e3, atol=1e-9)


def test_the_kernels_soft_min_is_soft_min_np_and_a_non_finite_state_is_not_clear():
    world = _cluttered(10)
    terms = ExactTerms(ObstacleIndex.build(world), P, TermCounts(), 200.0)
    x = _poses(world, 500, 11)
    found = terms.at(x)
    raw = terms.index.terms(x, P, terms.counts.features, terms.counts.points)
    values = np.concatenate((raw.corner_values.reshape(len(x), 2, -1), raw.point_values), axis=-1)
    np.testing.assert_allclose(found.rows, soft_min_np(values, 200.0), atol=1e-12)
    np.testing.assert_allclose(found.least, values.min(axis=-1), atol=0)
    x[3, 1] = np.nan
    bad = terms.at(x[:5])
    assert np.isnan(bad.rows[3]).all() and np.isnan(bad.least[3]).all() and np.isfinite(bad.rows[:3]).all()
