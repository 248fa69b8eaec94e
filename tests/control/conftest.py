"""Fixtures of the control tests: the shipped plant (stack.sim) driven by a few constant disturbances.

Offered as fixtures (``run_loop``, ``Disturbance``) because ``--import-mode=importlib`` allows no imports from
this folder.

The plant of :mod:`stack.sim.plant` (the one rig model at ``substeps`` per control period, its actuator limits,
a constant steering bias, a speed scale error and a trailer yaw-rate disturbance); the controller sees the
state through white measurement noise. The initial offset displaces the trailer axle sideways and turns both
bodies about it, the adverse way (the heading error carries the reversing trailer further off the path).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pytest

from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.world import FootprintChecker, World
from stack.sim.plant import Plant, PlantState, TickInput
from stack.core.reference import Reference, tracking_errors
from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class Disturbance:
    """What the plant does differently from the plan."""

    steer_bias: float = 0.0
    """Added to the delivered steer [rad]."""
    speed_scale: float = 0.0
    """Delivered speed = commanded * (1 + this)."""
    offset: float = 0.0
    """Initial sideways displacement of the trailer axle, to the left of the trailer [m]."""
    yaw_offset: float = 0.0
    """Initial rotation of both bodies about the trailer axle, applied with the sign of -offset [rad]."""
    trailer_yaw_rate: float = 0.0
    """Constant disturbance on the trailer yaw rate (lateral slip) [rad/s]."""
    position_noise: float = 0.0
    """Measurement noise on positions, std [m]."""
    yaw_noise: float = 0.0
    """Measurement noise on yaw angles, std [rad]."""


@dataclass(frozen=True, slots=True)
class LoopResult:
    """A closed-loop run in struct-of-arrays form."""

    t: np.ndarray
    """``[K + 1]`` times [s]."""
    x: np.ndarray
    """``[K + 1, 4]`` true states."""
    u: np.ndarray
    """``[K, 2]`` commands."""
    e_ct: np.ndarray
    """``[K + 1]`` trailer cross-track error [m]."""
    failed: np.ndarray
    """``[K]`` solver failure flags."""
    bias: np.ndarray
    """``[K]`` bias estimates [rad]."""
    iterations: np.ndarray
    """``[K]`` solver iterations."""


def initial_state(ref: Reference, d: Disturbance, p: VehicleParams) -> np.ndarray:
    """The planned start moved by the disturbance's offsets (about the trailer axle)."""
    x0 = ref.x[0]
    t = trailer_axle(x0, p)
    psi2 = x0[3]
    yaw = -math.copysign(d.yaw_offset, d.offset) if d.offset else d.yaw_offset
    pos = t + d.offset * np.array([-math.sin(psi2), math.cos(psi2)])
    return state_from_trailer(pos[0], pos[1], psi2 + yaw, x0[2] - x0[3], p)


def run_loop(controller, ref: Reference, p: VehicleParams, d: Disturbance, duration: float, dt: float = 0.1,
             substeps: int = 10, seed: int = 0, nan_at: tuple[int, ...] = ()) -> LoopResult:
    """Close the loop for ``duration`` seconds; ticks listed in ``nan_at`` get a NaN measurement."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / dt))
    world = World.build((-1e4, -1e4, 1e4, 1e4), [], 1.0)  # events are not asked for here
    plant = Plant(p, dt, substeps, FootprintChecker.build(world, p))
    tick = TickInput(d.steer_bias, 1.0 + d.speed_scale, np.array([0.0, 0.0, 0.0, d.trailer_yaw_rate]))
    state = PlantState(initial_state(ref, d, p), float(ref.u[0, 1]))
    xs, us, failed, bias, its = [state.x], [], [], [], []
    for k in range(n):
        noise = np.concatenate((rng.normal(0.0, d.position_noise, 2), rng.normal(0.0, d.yaw_noise, 2)))
        y = state.x + noise
        if k in nan_at:
            y = np.full(4, np.nan)
        out = controller.step(k * dt, y)
        u = np.asarray(out.u, dtype=float)
        assert u.shape == (2,) and np.all(np.isfinite(u)), f"non-finite command {u} at tick {k}"
        state = plant.step(state, u, tick)
        xs.append(state.x)
        us.append(u)
        failed.append(out.diagnostics.failed)
        bias.append(out.diagnostics.bias_estimate)
        its.append(out.diagnostics.iterations)
    x_arr = np.array(xs)
    e_ct, _ = tracking_errors(ref, x_arr, p)
    return LoopResult(dt * np.arange(n + 1), x_arr, np.array(us), e_ct, np.array(failed), np.array(bias),
                      np.array(its))


@pytest.fixture(name="Disturbance", scope="session")
def disturbance_type():
    """The :class:`Disturbance` record."""
    return Disturbance


@pytest.fixture(name="run_loop", scope="session")
def run_loop_fixture():
    """The :func:`run_loop` closed-loop simulator."""
    return run_loop


class RecordingBackend:
    """A solver backend that records what it was asked and returns the guess (a successful 'solve')."""

    def __init__(self):
        self.calls = []

    def solve(self, w0, lam_x0, lam_g0, p):
        from stack.control.solvers import SolveResult

        self.calls.append((w0.copy(), p.copy()))
        return SolveResult(w0.copy(), lam_x0.copy(), lam_g0.copy(), 1, "recorded", True)


@pytest.fixture
def recorder():
    """A fresh :class:`RecordingBackend`, to put in place of a tracker's backend."""
    return RecordingBackend()
