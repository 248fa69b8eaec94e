"""The model-error observer: steer bias, speed scale, the rig's lengths and the hitch sensor's bias."""

import dataclasses
import math

import numpy as np
import pytest

from stack.control.observer import N_RIG, ModelErrorObserver
from stack.core.config import ObserverConfig
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import plant_function

BELIEVED = VehicleParams()
TRUE = dataclasses.replace(BELIEVED, hitch_offset=BELIEVED.hitch_offset + 0.05,
                           trailer_wheelbase=BELIEVED.trailer_wheelbase + 0.03)
DT = 0.1


def _pattern(speed: float = 1.0, radius: float = 6.5, straight: float = 20.0, turn: float = 10.0) -> np.ndarray:
    """Forward: straight, a turn, straight, the mirror turn, straight; the steer ramped inside the actuator's rate."""
    u = []
    for length, curvature in ((straight, 0.0), (turn, 1 / radius), (straight, 0.0), (turn, -1 / radius),
                              (straight, 0.0)):
        u += [(speed, math.atan(BELIEVED.wheelbase * curvature))] * int(round(length / speed / DT))
    u = np.array(u)
    step = 0.8 * BELIEVED.max_steer_rate * DT
    for i in range(1, len(u)):
        u[i, 1] = u[i - 1, 1] + np.clip(u[i, 1] - u[i - 1, 1], -step, step)
    return u


def _drive(observer: ModelErrorObserver, u: np.ndarray, seed: int, hitch_bias: float, steer_bias: float = 0.0,
           noise: tuple[float, float, float] = (0.01, math.radians(0.2), math.radians(0.2))) -> None:
    """The true rig driven by ``u`` (kinematic, no process noise), measured with ``noise`` (position, yaw, hitch)
    and the hitch sensor's bias, fed to ``observer`` tick by tick as the tracker feeds it."""
    rng = np.random.default_rng(seed)
    advance = plant_function(TRUE, DT, 10)
    z, y_prev = np.zeros(5), None
    for k in range(len(u)):
        x = z[:4]
        psi1 = x[2] + rng.normal(0, noise[1])
        hitch = x[2] - x[3] + hitch_bias + rng.normal(0, noise[2])
        y = np.array([x[0] + rng.normal(0, noise[0]), x[1] + rng.normal(0, noise[0]), psi1, psi1 - hitch])
        if y_prev is not None:
            observer.update(y_prev, float(u[k - 2, 1]) if k >= 2 else 0.0, u[k - 1], y, DT)
        z = np.asarray(advance(z, u[k], 1.0, steer_bias, np.zeros(4))).ravel()
        y_prev = y


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_a_forward_drive_with_turns_finds_both_lengths_and_the_hitch_sensors_bias(seed):
    """Transients into and out of turns separate the two lengths; straight driving shows the sensor's bias. On a
    kinematic rig the errors come out within 2.5 of the filter's own sigma and within a centimetre (measured
    0.3-0.5 cm RMS over ten seeds)."""
    obs = ModelErrorObserver(BELIEVED, ObserverConfig(process_yaw=math.radians(0.01)))
    _drive(obs, _pattern(), seed, hitch_bias=math.radians(0.3), steer_bias=math.radians(1.5))
    g = obs.geometry()
    errors = (g.hitch_offset - TRUE.hitch_offset, g.trailer_wheelbase - TRUE.trailer_wheelbase,
              g.hitch_bias - math.radians(0.3))
    for e, sigma in zip(errors, (g.hitch_offset_std, g.trailer_wheelbase_std, g.hitch_bias_std)):
        assert abs(e) <= 2.5 * sigma, (errors, g)
    assert abs(errors[0]) < 0.01 and abs(errors[1]) < 0.01
    assert abs(g.hitch_offset + g.trailer_wheelbase - TRUE.hitch_offset - TRUE.trailer_wheelbase) < 0.01
    assert g.axle_std < 0.7 * math.hypot(0.05, 0.05)  # the data, not the prior, sets it
    assert abs(obs.bias - math.radians(1.5)) <= 3.0 * math.sqrt(obs.cov[N_RIG, N_RIG])  # it drifts by design (bias_drift)


def test_without_estimate_geometry_the_lengths_and_the_sensor_bias_stay_as_believed():
    obs = ModelErrorObserver(BELIEVED, ObserverConfig(estimate_geometry=False))
    _drive(obs, _pattern(straight=5.0, turn=5.0), 0, hitch_bias=math.radians(0.3))
    g = obs.geometry()
    assert (g.hitch_offset, g.trailer_wheelbase, g.hitch_bias) == (BELIEVED.hitch_offset,
                                                                    BELIEVED.trailer_wheelbase, 0.0)
    assert g.hitch_offset_std == 0.0 and g.axle_std == 0.0


def test_the_estimate_starts_from_the_prior_and_its_spread():
    prior = ObserverConfig(initial_hitch_offset_std=0.01, initial_trailer_wheelbase_std=0.02,
                           initial_hitch_offset_error=1.2 - BELIEVED.hitch_offset,
                           initial_trailer_wheelbase_error=2.7 - BELIEVED.trailer_wheelbase,
                           initial_hitch_bias=math.radians(0.2), initial_hitch_bias_std=math.radians(0.05))
    g = ModelErrorObserver(BELIEVED, prior).geometry()
    assert (g.hitch_offset, g.trailer_wheelbase) == pytest.approx((1.2, 2.7))
    assert (g.hitch_offset_std, g.trailer_wheelbase_std) == pytest.approx((0.01, 0.02))
    assert g.hitch_bias == pytest.approx(math.radians(0.2)) and g.hitch_bias_std == pytest.approx(math.radians(0.05))
    assert g.axle_std == pytest.approx(math.hypot(0.01, 0.02))


def test_the_corrected_measurement_takes_the_sensor_bias_out_of_the_trailer_yaw():
    obs = ModelErrorObserver(BELIEVED, ObserverConfig(initial_hitch_bias=math.radians(0.4)))
    y = np.array([1.0, 2.0, 0.5, 0.3])
    np.testing.assert_allclose(obs.corrected(y), [1.0, 2.0, 0.5, 0.3 + math.radians(0.4)])


def test_a_gap_restarts_the_rig_state_from_the_measurement_and_keeps_the_parameters():
    obs = ModelErrorObserver(BELIEVED, ObserverConfig())
    _drive(obs, _pattern(straight=5.0, turn=5.0), 0, hitch_bias=0.0, steer_bias=math.radians(1.5))
    before, cov = obs.theta.copy(), obs.cov[N_RIG:, N_RIG:].copy()
    far = np.array([50.0, 50.0, 0.0, 0.0])
    obs.update(far, 0.0, np.array([0.0, 0.0]), far, DT)  # standing still, far from where the filter left the rig
    np.testing.assert_allclose(obs.z[:2], far[:2], atol=0.02)  # not dragged from the old state
    np.testing.assert_allclose(obs.theta[:2], before[:2], atol=math.radians(0.05))
    assert np.all(np.diag(obs.cov[N_RIG:, N_RIG:]) <= 1.2 * np.diag(cov))  # a tick of drift, not the prior again


def test_trailer_gnss_fixes_pin_the_axle_distance_down_where_the_drive_alone_cannot():
    """A short drive says little about the lengths; fixes of the trailer axle's position tie them to the car's
    pose every tick. Measured: the axle distance's sigma 4.0 cm without fixes, 0.23 cm with them."""
    u = _pattern(straight=5.0, turn=5.0)
    sigma = {}
    for fixes in (False, True):
        obs = ModelErrorObserver(BELIEVED, ObserverConfig())
        rng = np.random.default_rng(5)
        advance = plant_function(TRUE, DT, 10)
        z, y_prev = np.zeros(5), None
        for k in range(len(u)):
            x = z[:4]
            y = x + np.concatenate((rng.normal(0, 0.01, 2), rng.normal(0, math.radians(0.2), 2)))
            if y_prev is not None:
                obs.update(y_prev, float(u[k - 2, 1]) if k >= 2 else 0.0, u[k - 1], y, DT)
                if fixes:
                    t = (x[0] - TRUE.hitch_offset * math.cos(x[2]) - TRUE.trailer_wheelbase * math.cos(x[3]),
                         x[1] - TRUE.hitch_offset * math.sin(x[2]) - TRUE.trailer_wheelbase * math.sin(x[3]))
                    obs.trailer_fix(np.array([t[0] + rng.normal(0, 0.02), t[1] + rng.normal(0, 0.02),
                                              x[3] + rng.normal(0, math.radians(0.5))]))
            z = np.asarray(advance(z, u[k], 1.0, 0.0, np.zeros(4))).ravel()
            y_prev = y
        g = obs.geometry()
        sigma[fixes] = g.axle_std
        error = g.hitch_offset + g.trailer_wheelbase - TRUE.hitch_offset - TRUE.trailer_wheelbase
        assert abs(error) <= 2.5 * g.axle_std
    assert sigma[True] < 0.01 and sigma[True] < 0.4 * sigma[False], sigma


def test_a_fix_before_the_first_update_is_ignored():
    obs = ModelErrorObserver(BELIEVED, ObserverConfig())
    before = obs.z.copy()
    obs.trailer_fix(np.array([1.0, 2.0, 0.3]))
    np.testing.assert_array_equal(obs.z, before)
