"""The safety layer's sweep: stopping distances, paths cut at a travel and resampled, the command held."""

from __future__ import annotations

import numpy as np
import pytest

from stack.core.vehicle import VehicleParams
from stack.safety.rollouts import HeldPath
from stack.safety.sweep import SPACING, along, held, speed_within, stopping_distance

P = VehicleParams()


def test_the_speed_within_a_distance_is_the_stopping_distance_inverted():
    for v in (0.0, 0.1, 0.7, 1.5):
        assert speed_within(stopping_distance(v, 0.1, 1.5), 0.1, 1.5) == pytest.approx(v)
    assert stopping_distance(-1.0, 0.1, 2.0) == pytest.approx(0.1 + 0.25)
    assert speed_within(-0.1, 0.1, 1.5) == 0.0


def test_a_path_is_cut_at_the_travel_and_resampled_within_the_spacing():
    path = np.array([[s, 0.0, 0.0, 0.0] for s in np.linspace(0.0, -3.0, 31)])  # 0.1 m steps, in reverse
    states, travel = along(path, 0.42)
    assert travel[0] == 0.0 and travel[-1] == pytest.approx(0.42)
    assert np.diff(travel).max() <= SPACING + 1e-12
    np.testing.assert_allclose(states[:, 0], -travel)
    short, t_short = along(path[:3], 5.0)  # a path shorter than the distance ends where it ends
    assert t_short[-1] == pytest.approx(0.2) and short[-1, 0] == pytest.approx(-0.2)


def test_yaws_are_interpolated_across_the_wrap():
    path = np.array([[0.0, 0.0, np.pi - 0.01, np.pi - 0.01], [-0.1, 0.0, -np.pi + 0.01, -np.pi + 0.01]])
    states, _ = along(path, 0.1)
    assert np.all(np.abs(np.abs(states[:, 2]) - np.pi) < 0.011)


def test_the_command_held_travels_the_distance_on_its_arc():
    x0 = np.zeros(4)
    states, travel = held(HeldPath(P), x0, np.array([-0.8, 0.3]), 0.6)
    assert travel[-1] == pytest.approx(0.6) and np.diff(travel).max() <= SPACING + 1e-12
    arc = np.linalg.norm(np.diff(states[:, :2], axis=0), axis=1).sum()
    assert arc == pytest.approx(0.6, rel=1e-3)
    assert states[-1, 0] < 0.0 and states[-1, 2] != 0.0  # backwards, turning
    assert held(HeldPath(P), x0, np.array([0.0, 0.0]), 0.0)[0].shape == (1, 4)


def test_a_path_longer_than_one_call_goes_on_from_where_the_last_call_ended():
    from stack.core.rig import hold_rollout

    x0 = np.array([1.0, 2.0, 0.3, 0.1])
    states, travel = held(HeldPath(P), x0, np.array([-1.0, 0.2]), 2.0)  # 40 samples: two calls
    assert len(states) == 41 and travel[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(states, hold_rollout(x0, np.array([-1.0, 0.2]), 0.05, 40, P), atol=1e-12)


def test_no_outline_point_moves_further_than_the_displacement_bound():
    from stack.core.footprint import body_polygons
    from stack.safety.sweep import displacement

    rng = np.random.default_rng(3)
    for _ in range(300):
        a = np.array([*rng.uniform(-5, 5, 2), *rng.uniform(-3, 3, 2)])
        b = a + np.array([*rng.normal(0, 0.5, 2), *rng.normal(0, 0.3, 2)])
        moved = np.linalg.norm(body_polygons(b, P) - body_polygons(a, P), axis=-1).max()
        assert moved <= displacement(a, b, P) + 1e-9


def test_the_compiled_bound_is_the_largest_displacement_along_both_paths():
    from stack.safety.sweep import car_reach, displacement, trailer_reach
    from stack.safety.sweep_kernels import moved_along

    rng = np.random.default_rng(8)
    x0 = np.array([1.0, 2.0, 0.4, 0.2])
    held_states = x0 + np.cumsum(rng.normal(0, 0.03, (10, 4)), axis=0)
    intent = x0 + np.cumsum(rng.normal(0, 0.05, (31, 4)), axis=0)
    intent[0] = x0
    got = moved_along(x0, held_states, intent, 0.3, P.hitch_offset, car_reach(P), trailer_reach(P))
    travel = np.concatenate(([0.0], np.cumsum(np.hypot(*np.diff(intent[:, :2], axis=0).T))))
    last = int(np.argmax(travel >= 0.3)) if travel[-1] >= 0.3 else len(intent) - 1
    raw = intent[:last + 1]
    expected = max(displacement(x0, held_states, P).max(),
                   displacement(x0, raw[1:], P).max() + displacement(raw[:-1], raw[1:], P).max())
    assert got == pytest.approx(expected, rel=1e-12)
    assert moved_along(x0, held_states, np.zeros((0, 4)), 0.3, P.hitch_offset, car_reach(P), trailer_reach(P)) \
        == pytest.approx(displacement(x0, held_states, P).max(), rel=1e-12)
