"""The safety layer's pose: recent measurements carried to now, averaged."""

from __future__ import annotations

import numpy as np

from stack.core.rig import hold
from stack.core.vehicle import VehicleParams
from stack.safety.pose_filter import CarriedMean

P = VehicleParams()


def _drive(ticks: int, u: np.ndarray, noise: float, rng: np.random.Generator):
    """True states of a rig holding ``u``, and their measurements with position noise ``noise``."""
    x, truth, measured = np.zeros(4), [], []
    for _ in range(ticks):
        truth.append(x)
        measured.append(x + np.r_[rng.normal(0.0, noise, 2), 0.0, 0.0])
        x = hold(x, u, 0.1, P, substeps=4)
    return np.array(truth), np.array(measured)


def test_without_noise_the_pose_is_the_state_even_on_a_turn():
    u = np.array([-0.8, 0.2])
    truth, measured = _drive(30, u, 0.0, np.random.default_rng(0))
    f = CarriedMean(P, 0.1, 5)
    poses = [f.update(m, None if k == 0 else u) for k, m in enumerate(measured)]
    np.testing.assert_allclose(np.array(poses), truth, atol=2e-4)


def test_averaging_five_measurements_divides_the_noise_by_about_the_root_of_five():
    u = np.array([-0.8, 0.0])
    truth, measured = _drive(2000, u, 0.01, np.random.default_rng(1))
    f = CarriedMean(P, 0.1, 5)
    poses = np.array([f.update(m, None if k == 0 else u) for k, m in enumerate(measured)])
    raw = (measured - truth)[10:, 1].std()
    averaged = (poses - truth)[10:, 1].std()
    assert 0.8 / np.sqrt(5) < averaged / raw < 1.2 / np.sqrt(5)


def test_a_missing_measurement_leaves_the_carried_mean_and_nothing_gives_nan():
    f = CarriedMean(P, 0.1, 3)
    assert np.isnan(f.update(np.full(4, np.nan), None)).all()
    first = f.update(np.zeros(4), None)
    carried = f.update(np.full(4, np.nan), np.array([1.0, 0.0]))
    assert carried[0] > first[0] and np.isfinite(carried).all()


def test_the_spread_of_the_averaged_measurements_gives_the_poses_uncertainty():
    u = np.array([-0.8, 0.0])
    for noise in (0.01, 0.03):
        truth, measured = _drive(600, u, noise, np.random.default_rng(2))
        f = CarriedMean(P, 0.1, 5)
        for k, m in enumerate(measured):
            f.update(m, None if k == 0 else u)
        assert 0.8 * noise / np.sqrt(5) < f.pose_std[1] < 1.2 * noise / np.sqrt(5)
        assert f.pose_std[3] < 1e-9  # the yaws were measured exactly
