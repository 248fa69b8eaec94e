"""The per-step disc linearisation on generated code (stack.optim.clearance) gives the numbers of the numpy blocks."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from stack.core.footprint import disc_cover
from stack.core.geometry import box_polygon
from stack.core.grid import distance_field, rasterise
from stack.core.vehicle import VehicleParams
from stack.core.world import World
from stack.optim.blocks import affine_clearance, body_soft_min_np, linearise_clearance
from stack.optim.clearance import DiscLinearisation, field_table
from stack.optim.compiled import CodeCache

P = VehicleParams()
N = 7
needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler on this machine")


@pytest.fixture(scope="module")
def field():
    boxes = [box_polygon(-3.0, -3.5, 6.0, 2.0, 0.3), box_polygon(5.0, 3.0, 3.0, 1.5, 0.0)]
    world = World.build((-12, -6, 12, 6), boxes, 0.1)
    return distance_field(rasterise(world))


@pytest.fixture(scope="module")
def compiled(tmp_path_factory):
    cover = disc_cover(P, 8, 6)
    lin = DiscLinearisation(P, cover, N, 0.05, 40.0, CodeCache(tmp_path_factory.mktemp("code")))
    assert lin.compiled
    return lin


def _states(rng, n=N):
    x = rng.uniform([-8, -3, -np.pi, -np.pi], [8, 3, np.pi, np.pi], size=(n, 4))
    x[:, 3] = x[:, 2] - rng.uniform(-0.8, 0.8, n)
    return x


def _per_piece(field, cover, states, also_at, margin=0.05, sharpness=40.0):
    """The models and body gaps one piece at a time, as the tracker computed them before."""
    centres = cover.centres(states, P)
    models = linearise_clearance(field, centres)
    gap = affine_clearance(models, centres) - cover.radii - margin
    n_car = len(cover.car_offsets)
    other = field.at(cover.centres(also_at, P)) - cover.radii - margin
    low = np.stack((gap[:, :n_car].min(axis=1), gap[:, n_car:].min(axis=1)), axis=1)
    return (models, body_soft_min_np(gap, n_car, sharpness), low, body_soft_min_np(other, n_car, sharpness))


@needs_cc
def test_the_generated_linearisation_equals_the_per_piece_formulation_inside_the_map(field, compiled):
    rng = np.random.default_rng(1)
    table = field_table(field)
    for _ in range(5):
        states, also_at = _states(rng), _states(rng)
        got = compiled(field, table, states, also_at)
        want = _per_piece(field, compiled.cover, states, also_at)
        assert [g.shape for g in got] == [w.shape for w in want] == [(N, 14, 3), (N, 2), (N, 2), (N, 2)]
        for g, w in zip(got, want):
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-11)


@needs_cc
@pytest.mark.parametrize("where", ["edge", "off the map", "nan"])
def test_near_the_maps_edge_off_it_or_at_non_finite_states_it_takes_the_lookups_own_rules(field, compiled, where):
    rng = np.random.default_rng(2)
    states, also_at = _states(rng), _states(rng)
    if where == "edge":
        states[3, :2] = [11.5, 0.0]  # the car's front discs within a cell of the right edge
    elif where == "off the map":
        also_at[0, :2] = [30.0, 30.0]
    else:
        states[2, 0] = np.nan
    got = compiled(field, field_table(field), states, also_at)
    want = _per_piece(field, compiled.cover, states, also_at)
    for g, w in zip(got, want):
        np.testing.assert_allclose(g, w, rtol=0, atol=1e-11, equal_nan=True)


def test_without_a_cache_or_a_compiler_it_runs_on_the_numpy_blocks(field, tmp_path):
    cover = disc_cover(P, 8, 6)
    notices: list[str] = []
    for code in (None, CodeCache(None), CodeCache(tmp_path, notices.append, compiler="no-such-compiler-here")):
        lin = DiscLinearisation(P, cover, N, 0.05, 40.0, code)
        assert not lin.compiled
        rng = np.random.default_rng(3)
        states, also_at = _states(rng), _states(rng)
        for g, w in zip(lin(field, field_table(field), states, also_at), _per_piece(field, cover, states, also_at)):
            np.testing.assert_allclose(g, w, rtol=0, atol=1e-11)
    assert len(notices) == 1 and "no C compiler" in notices[0]


def test_the_table_holds_the_field_and_its_central_differences(field):
    table = field_table(field).reshape(field.distance.shape + (3,))
    h = field.resolution
    np.testing.assert_array_equal(table[..., 0], field.distance)
    np.testing.assert_allclose(table[5, 7, 1], (field.distance[5, 8] - field.distance[5, 6]) / (2 * h))
    np.testing.assert_allclose(table[5, 7, 2], (field.distance[6, 7] - field.distance[4, 7]) / (2 * h))
    assert not table.flags.writeable
