"""A calibration drive: the simulated rig driven forward through a pattern in open space while the observer
estimates its lengths and its hitch sensor's bias; the result starts the estimator of later runs.

Why this pattern (see the observer's docstring for the model):

- steady driving identifies only a combination of the two lengths (a steady circle measures ``L_T + L_H cos phi``),
  so the pattern steps into turns: the transients, over about three trailer lengths, separate them;
- a straight segment shows the hitch sensor's bias (a hitch angle that reads non-zero on a straight trailer), and
  driving both ways round cancels what a bias would do to the lengths;
- forward, at the rig's speed limit up to 1.5 m/s, twice round: the signal a length error leaves grows with the
  distance driven while the per-tick process noise does not. Measured on the default rig and disturbances over
  ten seeds: one round (80 m) left 1.5 cm RMS on L_H + L_T, two rounds (160 m, 107 s) 0.9 cm, each length 1.3-1.8
  cm, every error within two of the filter's sigma.

The drive meets the scenario's disturbances (steer bias and noise, speed scale, slip, process noise, the
model error) and its sensors, off the scenario's map; the push and the start offsets are the scenario's own
events and stay out of it.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

# read and to_yaml_dict are re-exported: the calibration's drive and its file are one topic for a caller.
from stack.calibration_file import Calibration, observer_from, read, to_yaml_dict  # noqa: F401
from stack.control.observer import ModelErrorObserver
from stack.core.kinematics import trailer_axle
from stack.core.rig import actual_vehicle
from stack.core.vehicle import VehicleParams
from stack.optim.blocks import plant_function
from stack.scenario import Scenario
from stack.sim.disturbances import realise

ROUNDS = 2
"""Times the pattern is driven (each: straight, a left turn, straight, a right turn, straight)."""


@dataclass(frozen=True, slots=True)
class Pattern:
    """The drive's commands and what it is."""

    u: np.ndarray
    """``[K, 2]`` commands (speed, steer) per tick, the steer ramped inside the actuator's rate."""
    length: float
    """Distance driven [m]."""
    duration: float
    """[s]"""
    radius: float
    """The turns' radius [m]."""


@dataclass(frozen=True, slots=True)
class CalibrationDrive:
    """A drive and what it gave: the result, and per tick the true state and the estimate (for the drawings)."""

    calibration: Calibration
    pattern: Pattern
    t: np.ndarray
    """``[K]`` [s]"""
    x: np.ndarray
    """``[K, 4]`` the true states."""
    geometry: np.ndarray
    """``[K, 7]`` the estimate per tick (:data:`stack.core.records.GEOMETRY_COLUMNS`)."""
    simulated: VehicleParams
    """The simulated rig (believed plus model error)."""
    hitch_bias: float
    """The simulated hitch sensor's bias [rad]."""


def pattern(v: VehicleParams, dt: float) -> Pattern:
    """The calibration pattern for rig ``v`` (see the module docstring): turns of 6.5 m radius or twice the rig's
    tightest, each about three axle distances long, between straights of five."""
    reach = abs(v.hitch_offset) + v.trailer_wheelbase
    radius = max(6.5, 2.0 * v.wheelbase / math.tan(v.max_steer))
    speed = min(1.5, v.max_speed)
    straight, turn = max(20.0, 5.0 * reach), max(10.0, 3.0 * reach)
    segments = [(straight, 0.0), (turn, 1.0 / radius), (straight, 0.0), (turn, -1.0 / radius)] * ROUNDS
    segments.append((straight, 0.0))
    rows = []
    for length, curvature in segments:
        rows += [(speed, math.atan(v.wheelbase * curvature))] * int(round(length / speed / dt))
    u = np.array(rows)
    step = 0.8 * v.max_steer_rate * dt
    for i in range(1, len(u)):
        u[i, 1] = u[i - 1, 1] + np.clip(u[i, 1] - u[i - 1, 1], -step, step)
    return Pattern(u, float(sum(s for s, _ in segments)), len(u) * dt, radius)


def drive(sc: Scenario, seed: int = 0) -> CalibrationDrive:
    """Drive the scenario's simulated rig through :func:`pattern` and estimate its geometry, from the scenario's
    believed vehicle and its observer's prior."""
    v, dt, cfg = sc.vehicle, sc.controller.dt, sc.controller
    pat = pattern(v, dt)
    rig = actual_vehicle(v, sc.disturbances.model_error)
    real = realise(sc.disturbances, len(pat.u) + 1, dt, np.random.SeedSequence(seed), sc.sensors)
    advance = plant_function(rig, dt, sc.sim.substeps, sc.disturbances.model_error.steer_lag)
    observer = ModelErrorObserver(v, dataclasses.replace(cfg.observer, estimate_geometry=True), cfg.substeps)
    z = np.zeros(5)
    xs, rows, y_prev = [], [], None
    for k, u in enumerate(pat.u):
        y = real.measure(z[:4], k)
        if y_prev is not None:
            # The actuator ends each period at its command (the pattern keeps inside the rate): the steer in force
            # at the start of a period is the command before, as the tracker assumes.
            observer.update(y_prev, float(pat.u[k - 2, 1]) if k >= 2 else 0.0, pat.u[k - 1], y, dt)
        xs.append(z[:4].copy())
        rows.append(observer.geometry().row())
        tick = real.tick_input(k)
        z = np.asarray(advance(z, u, tick.speed_scale, tick.steer_offset, tick.rate)).ravel()
        z[:4] += real.process_noise[k]
        y_prev = y
    cal = Calibration(observer.geometry(), pat.length, pat.duration)
    return CalibrationDrive(cal, pat, dt * np.arange(len(pat.u)), np.array(xs), np.array(rows), rig,
                            sc.sensors.hitch_angle.bias)


def with_calibration(sc: Scenario, cal: Calibration) -> Scenario:
    """``sc`` whose observer starts from ``cal`` (:func:`stack.calibration_file.observer_from`, and the observer on):
    the believed vehicle, what the plan is made for, stays."""
    ctl = sc.controller
    return dataclasses.replace(sc, controller=dataclasses.replace(
        ctl, estimate_bias=True, observer=observer_from(cal, sc.vehicle, ctl.observer)))


def trailer_path(d: CalibrationDrive) -> np.ndarray:
    """``[K, 2]`` the true trailer axle over the drive."""
    return trailer_axle(d.x, d.simulated)
