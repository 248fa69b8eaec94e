"""The compiled branch screening (stack.planning.screen_kernel) against the array formulation it replaced."""

from __future__ import annotations

import math

import numpy as np

from stack.core.config import PlannerConfig
from stack.core.geometry import box_polygon
from stack.core.kinematics import state_from_trailer
from stack.core.map_context import MapContext
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.planning import clearance_cap
from stack.planning.safety import SafetyChecker

P = VehicleParams()
CFG = PlannerConfig()


def _checker() -> SafetyChecker:
    obstacles = [box_polygon(0.0, 0.0, 4.0, 2.0, 0.3), box_polygon(-6.0, 4.0, 1.0, 5.0, 0.0),
                 [[5.0, 3.0], [8.0, 4.0], [6.0, 6.5]]]
    world = World.build((-12.0, -8.0, 12.0, 8.0), obstacles, 0.1)
    return SafetyChecker.build(MapContext.build(world, P, clearance_cap(P, CFG)), CFG)


def _branches(rng, count: int, samples: int) -> np.ndarray:
    """``[count, samples, 4]`` random walks of the trailer pose over the map, hitch up to +-60 deg."""
    start = np.stack([rng.uniform(-11.0, 11.0, count), rng.uniform(-7.0, 7.0, count),
                      rng.uniform(-math.pi, math.pi, count), rng.uniform(-0.6, 0.6, count)], axis=-1)
    steps = np.cumsum(rng.normal(0.0, [0.1, 0.1, 0.03, 0.05], (count, samples, 4)), axis=1)
    poses = start[:, None] + steps
    return np.stack([[state_from_trailer(*pose, P) for pose in branch] for branch in poses])


def _reference(safety: SafetyChecker, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The numpy formulation: hitch limit, disc lower bounds against their radii plus the margin, the exact test
    where the discs cannot vouch, and the disc gap moved out to the body's side."""
    p, cover = safety.footprint.params, safety.cover
    bound = safety.grid.lower_bound(cover.centres(x, p))  # [B, S, D]
    ok = np.all(np.abs(x[..., 2] - x[..., 3]) <= safety.hitch_limit, axis=-1)
    doubtful = ~np.all(bound >= cover.radii + safety.margin, axis=-1)
    exact = ok[:, None] & doubtful
    hit = np.zeros(doubtful.shape, dtype=bool)
    hit[exact] = safety.footprint.collides(x[exact], safety.margin)
    clearance = (bound - cover.radii + cover.side_offsets(p)).min(axis=(-1, -2))
    return ok & ~hit.any(axis=-1), clearance


def test_screen_matches_the_array_formulation():
    safety = _checker()
    x = _branches(np.random.default_rng(3), 400, 10)
    safe, clearance = safety.screen(x)
    ref_safe, ref_clearance = _reference(safety, x)
    np.testing.assert_array_equal(safe, ref_safe)
    np.testing.assert_allclose(clearance, ref_clearance, rtol=0.0, atol=1e-12)
    # Every outcome is represented, so the agreement means something: off-map samples give -inf.
    assert 0.1 < safe.mean() < 0.9 and np.isneginf(clearance).any() and np.isfinite(clearance).any()


def test_screen_takes_views_and_agrees_with_safe():
    safety = _checker()
    x = _branches(np.random.default_rng(4), 50, 11)
    safe, clearance = safety.screen(x[:, 1:])  # a strided view, as the search passes it
    np.testing.assert_array_equal(safe, safety.safe(np.ascontiguousarray(x[:, 1:])))
    np.testing.assert_array_equal(clearance, safety.screen(x[:, 1:].copy())[1])


def test_screen_of_no_branches():
    safe, clearance = _checker().screen(np.zeros((0, 10, 4)))
    assert safe.shape == (0,) and clearance.shape == (0,)
