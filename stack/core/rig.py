"""The one rig model: the kinematics (eqs. 1-6), the steering actuator as the plant applies it, one integrator.

A control period starts from the rig state ``x = (x_r, y_r, psi1, psi2)`` and the actuator angle ``steer``,
and a command ``(v_cmd, steer_cmd)`` holds over it:

- the delivered speed is ``clip(v_cmd, +-max_speed) * speed_gain``;
- the actuator ramps linearly from ``steer`` to ``clip(steer_cmd, +-max_steer)``, reaching it at the period's
  end unless that is more than ``max_steer_rate * period`` away (then it ends that far along);
  with a ``steer_lag`` (a model error of the plant) it instead follows the clipped command as a first-order
  lag, never faster than ``max_steer_rate``;
- the wheels see the actuator angle plus ``wheel_offset`` (a bias, steering noise);
- ``rate`` is an additive state-rate disturbance (lateral slip) held over the period.

The actuator angle is integrated as a fifth state, so one RK4 scheme (:func:`integrate`) serves the plant
(numpy, fine steps), the refinement, the NMPC stage and the observer (CasADi); the planner's rollouts, whose
wheel angle is held over a sample, use the same scheme without the actuator state (:func:`hold`). Every
function here takes a math namespace ``m`` (:data:`NUMPY_MATH` or :func:`casadi_math`), so the same lines are
evaluated on arrays or built into a symbolic graph.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, Sequence

import numpy as np

from stack.core.config import ModelError
from stack.core.kinematics import NUMPY_MATH, casadi_math, rates
from stack.core.vehicle import VehicleParams

__all__ = ["NUMPY_MATH", "actual_vehicle", "advance", "advance_np", "casadi_math", "hold", "hold_rollout", "hold_vector", "integrate",
           "steer_after"]

Components = Sequence[Any]
"""A state as a sequence of scalar components (floats, numpy arrays broadcasting together, or CasADi symbols)."""


def integrate(f: Callable[[Any], Any], z, h, substeps: int):
    """``substeps`` classical RK4 steps of ``dz/dt = f(z)`` over a total time ``h`` (``h`` may be symbolic).

    ``z`` is one vector object (a numpy array with the components on its first axis, or a CasADi column) and
    ``f`` returns the same kind: arithmetic on whole vectors keeps the numpy form to a few calls per stage.
    """
    step = h / substeps
    for _ in range(substeps):
        k1 = f(z)
        k2 = f(z + 0.5 * step * k1)
        k3 = f(z + 0.5 * step * k2)
        k4 = f(z + step * k3)
        z = z + step / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return z


def steer_after(steer, steer_cmd, period, p: VehicleParams, m: Any = NUMPY_MATH):
    """The actuator angle at the end of a period without lag: the clipped command, at most a rate step away."""
    target = m.clip(steer_cmd, -p.max_steer, p.max_steer)
    step = p.max_steer_rate * period
    return steer + m.clip(target - steer, -step, step)


def advance(x: Components, steer, v_cmd, steer_cmd, period, substeps: int, p: VehicleParams,
            m: Any = NUMPY_MATH, *, speed_gain=1.0, wheel_offset=0.0, rate: Components | None = None,
            steer_lag: float = 0.0, limits: bool = True) -> tuple[tuple, Any]:
    """One control period of the rig: ``(x_next components, steer_next)``; see the module docstring.

    ``limits`` False skips the speed and steer clipping, for callers that keep the command inside the limits
    by constraints of their own (an optimiser, where a clip's kink at an active bound would mislead the
    derivatives); inside the limits both forms are the same function.
    """
    speed = (m.clip(v_cmd, -p.max_speed, p.max_speed) if limits else v_cmd) * speed_gain
    if steer_lag > 0.0:
        target = m.clip(steer_cmd, -p.max_steer, p.max_steer) if limits else steer_cmd

        def steer_rate(a):
            return m.clip((target - a) / steer_lag, -p.max_steer_rate, p.max_steer_rate)
    else:
        slope = ((steer_after(steer, steer_cmd, period, p, m) if limits else steer_cmd) - steer) / period

        def steer_rate(a):
            return slope

    def f(z):
        d = rates(z[2], z[3], speed, z[4] + wheel_offset, p, m)
        if rate is not None:
            d = tuple(di + ri for di, ri in zip(d, rate))
        return m.vec((*d, steer_rate(z[4])))

    z = integrate(f, m.vec((*x, steer)), period, substeps)
    return tuple(z[i] for i in range(4)), z[4]


def advance_np(x: np.ndarray, steer, u_cmd: np.ndarray, period: float, substeps: int, p: VehicleParams,
               **kwargs) -> tuple[np.ndarray, Any]:
    """:func:`advance` on arrays: ``x[..., 4]``, ``u_cmd[..., 2]`` -> ``(x_next[..., 4], steer_next[...])``."""
    x = np.asarray(x, dtype=float)
    u_cmd = np.asarray(u_cmd, dtype=float)
    comps, steer_next = advance(tuple(np.moveaxis(x, -1, 0)), steer, u_cmd[..., 0], u_cmd[..., 1], period,
                                substeps, p, NUMPY_MATH, **kwargs)
    shape = np.broadcast_shapes(x.shape[:-1], u_cmd.shape[:-1], np.shape(steer))
    return np.stack(np.broadcast_arrays(*comps, np.empty(shape))[:4], axis=-1), steer_next


def actual_vehicle(believed: VehicleParams, error: ModelError) -> VehicleParams:
    """The rig the plant simulates: the believed one with the model error's geometry offsets added."""
    return dataclasses.replace(believed, wheelbase=believed.wheelbase + error.wheelbase,
                               hitch_offset=believed.hitch_offset + error.hitch_offset,
                               trailer_wheelbase=believed.trailer_wheelbase + error.trailer_wheelbase)


def hold_vector(z, v, steer, dt, p: VehicleParams, m: Any, substeps: int = 1):
    """:func:`hold` of one state vector ``z`` (a CasADi column, or a numpy array with the components on its first
    axis) over any math namespace."""
    return integrate(lambda s: m.vec(rates(s[2], s[3], v, steer, p, m)), z, dt, substeps)


def hold(x: np.ndarray, u: np.ndarray, dt: float, p: VehicleParams, substeps: int = 1) -> np.ndarray:
    """``x[..., 4]`` after ``dt`` with the wheel inputs ``u[..., 2] = (v_r, delta_f)`` held (no actuator, no limits).

    The planner's rollouts: a primitive's inputs are what the wheels get, sample by sample. The same
    :func:`integrate` as :func:`advance`, without the actuator state, which a held steer leaves unchanged
    (this is the search's inner loop: half the work of carrying it).
    """
    x = np.asarray(x, dtype=float)
    u = np.asarray(u, dtype=float)
    v, steer = u[..., 0], u[..., 1]
    z0 = np.moveaxis(np.broadcast_to(x, np.broadcast_shapes(x.shape, u.shape[:-1] + (4,))), -1, 0)

    def f(z):
        out = np.empty(z.shape)
        out[0], out[1], out[2], out[3] = rates(z[2], z[3], v, steer, p)
        return out

    return np.moveaxis(integrate(f, z0, dt, substeps), 0, -1)


def hold_rollout(x0: np.ndarray, u: np.ndarray, dt: float, steps: int, p: VehicleParams) -> np.ndarray:
    """:func:`hold` repeated ``steps`` times with the same inputs: ``x[steps + 1, ..., 4]``, the start included."""
    x = np.broadcast_to(x0, np.broadcast_shapes(np.shape(x0), np.shape(u)[:-1] + (4,))).astype(float)
    out = np.empty((steps + 1,) + x.shape)
    out[0] = x
    for k in range(steps):
        x = hold(x, u, dt, p)
        out[k + 1] = x
    return out
