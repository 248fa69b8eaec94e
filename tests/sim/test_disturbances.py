"""Disturbance realisations: one seeded draw, reproducible, each kind on its own, the start moved as configured."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from stack.core.config import DisturbanceConfig, HitchSensor, PoseSensor, Push, SensorsConfig
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.vehicle import VehicleParams
from stack.sim.disturbances import realise

P = VehicleParams()
NONE = DisturbanceConfig(steer_bias=0.0, steer_noise=0.0, speed_scale_error=0.0, trailer_yaw_rate_noise=0.0,
                         process_noise_position=0.0, process_noise_yaw=0.0, initial_offset=0.0,
                         initial_yaw_offset=0.0)
ARRAYS = ("steer_noise", "yaw_rate_noise", "process_noise", "measurement_noise")


def test_the_same_seed_gives_the_same_realisation_and_another_seed_another():
    cfg = DisturbanceConfig()
    a, b, c = (realise(cfg, 200, 0.1, np.random.SeedSequence(s)) for s in (5, 5, 6))
    for name in ARRAYS:
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
        assert not np.array_equal(getattr(a, name), getattr(c, name))


def test_with_everything_off_nothing_happens():
    r = realise(NONE, 50, 0.1, np.random.SeedSequence(0), SensorsConfig.exact())
    for name in ARRAYS:
        assert not np.any(getattr(r, name))
    assert r.steer_bias == 0.0 and r.speed_scale == 1.0 and r.push_tick == -1
    x0 = state_from_trailer(3.0, 4.0, 0.5, 0.1, P)
    np.testing.assert_allclose(r.initial_state(x0, P), x0, atol=1e-12)


@pytest.mark.parametrize("name,key,std", [("steer_noise", "steer_noise", 0.01),
                                          ("yaw_rate_noise", "trailer_yaw_rate_noise", 0.02),
                                          ("measurement_noise", "position_noise", 0.03)])
def test_each_noise_has_its_configured_spread(name, key, std):
    if key == "position_noise":
        r = realise(NONE, 20000, 0.1, np.random.SeedSequence(1), SensorsConfig(PoseSensor(std, 0.0)))
    else:
        r = realise(dataclasses.replace(NONE, **{key: std}), 20000, 0.1, np.random.SeedSequence(1))
    values = np.asarray(getattr(r, name))
    if values.ndim == 2:
        values = values[:, :2]  # position columns
    assert values.std() == pytest.approx(std, rel=0.03)  # 20,000 samples: the std's std is ~0.5 %
    assert abs(values.mean()) < 4 * std / math.sqrt(values.size)


def test_the_initial_offset_moves_the_trailer_sideways_and_turns_both_bodies():
    r = realise(dataclasses.replace(NONE, initial_offset=0.2, initial_yaw_offset=math.radians(3.0)), 10, 0.1,
                np.random.SeedSequence(0))
    x0 = state_from_trailer(0.0, 0.0, 0.0, math.radians(5.0), P)  # trailer heading +x
    x = r.initial_state(x0, P)
    np.testing.assert_allclose(trailer_axle(x, P), [0.0, 0.2], atol=1e-12)  # left of the trailer is +y
    assert x[3] == pytest.approx(math.radians(3.0))
    assert x[2] - x[3] == pytest.approx(math.radians(5.0))  # the hitch angle is kept


def test_the_push_lands_on_its_tick():
    r = realise(dataclasses.replace(NONE, push=Push(time=2.0, dx=0.1, dy=-0.2, dyaw=math.radians(4.0))), 100, 0.1,
                np.random.SeedSequence(0))
    assert r.push_tick == 20
    np.testing.assert_allclose(r.push, [0.1, -0.2, math.radians(4.0)])


@pytest.mark.parametrize("key", ["steer_noise", "trailer_yaw_rate_noise", "process_noise_position",
                                 "measurement_noise_position"])
def test_switching_one_kind_off_leaves_every_other_stream_as_it_was(key):
    """Each kind has its own child generator: zeroing one must not shift the others (it used to)."""
    cfg = DisturbanceConfig()
    full = realise(cfg, 300, 0.1, np.random.SeedSequence(11))
    if key == "measurement_noise_position":
        cut = realise(cfg, 300, 0.1, np.random.SeedSequence(11), SensorsConfig(PoseSensor(0.0, math.radians(0.2))))
    else:
        cut = realise(dataclasses.replace(cfg, **{key: 0.0}), 300, 0.1, np.random.SeedSequence(11))
    changed = {"steer_noise": "steer_noise", "trailer_yaw_rate_noise": "yaw_rate_noise",
               "process_noise_position": "process_noise", "measurement_noise_position": "measurement_noise"}[key]
    for name in ARRAYS:
        a, b = np.asarray(getattr(full, name)), np.asarray(getattr(cut, name))
        if name == changed:
            assert not np.array_equal(a, b)
        else:
            np.testing.assert_array_equal(a, b)


def test_the_measurement_reads_the_car_pose_and_the_hitch_angle_with_its_bias():
    sensors = SensorsConfig(PoseSensor(0.0, 0.0), HitchSensor(noise=0.0, bias=math.radians(0.5)))
    r = realise(NONE, 10, 0.1, np.random.SeedSequence(0), sensors)
    x = np.array([1.0, 2.0, 0.3, 0.1])
    np.testing.assert_allclose(r.measure(x, 3), [1.0, 2.0, 0.3, 0.1 - math.radians(0.5)], atol=1e-15)
    noisy = realise(NONE, 20000, 0.1, np.random.SeedSequence(2), SensorsConfig(PoseSensor(0.0, 0.0),
                                                                              HitchSensor(math.radians(0.2), 0.0)))
    hitch = np.array([x[2] - noisy.measure(x, k)[3] for k in range(20000)]) - (x[2] - x[3])
    assert hitch.std() == pytest.approx(math.radians(0.2), rel=0.03)


def test_a_longer_run_draws_the_same_first_ticks():
    a = realise(DisturbanceConfig(), 50, 0.1, np.random.SeedSequence(3))
    b = realise(DisturbanceConfig(), 80, 0.1, np.random.SeedSequence(3))
    for name in ARRAYS:
        np.testing.assert_array_equal(np.asarray(getattr(a, name)), np.asarray(getattr(b, name))[:50])


def test_a_trailer_gnss_fixes_at_its_rate_where_the_true_trailer_axle_is():
    from stack.core.config import TrailerPoseSensor
    from stack.core.vehicle import VehicleParams

    p = VehicleParams()
    exact = SensorsConfig(PoseSensor(0.0, 0.0), HitchSensor(0.0, 0.0), TrailerPoseSensor(rate=5.0, position_noise=0.0,
                                                                                         yaw_noise=0.0))
    r = realise(NONE, 40, 0.1, np.random.SeedSequence(0), exact)
    x = np.array([1.0, 2.0, 0.3, 0.1])
    assert r.trailer_every == 2
    np.testing.assert_allclose(r.trailer_fix(x, p, 4), [*trailer_axle(x, p), 0.1], atol=1e-12)
    assert r.trailer_fix(x, p, 5) is None
    assert realise(NONE, 40, 0.1, np.random.SeedSequence(0)).trailer_fix(x, p, 4) is None  # absent by default
    noisy = realise(NONE, 20000, 0.1, np.random.SeedSequence(4),
                    SensorsConfig(trailer_pose=TrailerPoseSensor(rate=10.0, position_noise=0.02)))
    fixes = np.array([noisy.trailer_fix(x, p, k) for k in range(20000)])
    assert (fixes[:, 0] - trailer_axle(x, p)[0]).std() == pytest.approx(0.02, rel=0.03)
