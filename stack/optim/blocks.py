"""Problem blocks on the rig model: its discrete stage, the plant and its replay, and the soft minimum.

The clearance rows of both optimisers are in :mod:`stack.optim.exact_clearance`.

Every compiled function takes the rig as an input, :data:`RIG_FIELDS` in one vector (:func:`rig_symbol`,
:func:`rig_values`), never as constants: its generated code, and the hash it is cached by, are then the same for
every rig, so an estimate, a new rig or a preset never compiles anything.
"""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np

from stack.core.kinematics import casadi_math
from stack.core.rig import advance
from stack.core.vehicle import VehicleParams


RIG_FIELDS: tuple[str, ...] = tuple(f.name for f in dataclasses.fields(VehicleParams) if f.type in ("float", float))
"""The numeric fields of :class:`~stack.core.vehicle.VehicleParams`, in the order of a rig vector (the coupling's kind
is not one: no compiled function tests the bodies against each other)."""
RIG_SIZE = len(RIG_FIELDS)
"""Length of a rig vector."""


def rig_symbol(name: str = "rig") -> ca.SX:
    """A rig vector's symbol (``[RIG_SIZE]``)."""
    return ca.SX.sym(name, RIG_SIZE)


def rig_from(values) -> VehicleParams:
    """The rig of a rig vector (CasADi symbols or numbers): the model's lines only do arithmetic with its fields,
    so the same code builds a graph with the whole rig as an input."""
    return VehicleParams(**{n: values[i] for i, n in enumerate(RIG_FIELDS)})


def rig_values(p: VehicleParams) -> np.ndarray:
    """``p`` as a rig vector."""
    return np.array([getattr(p, n) for n in RIG_FIELDS], dtype=float)


def stage_model(dt: float | None, substeps: int, *, geometry: bool = False) -> ca.Function:
    """One period of the one rig model: ``F(x[4], steer, v, steer_cmd, bias, gain, rig[R]) -> x+``.

    The actuator ramps from ``steer`` to ``steer_cmd`` over the period, exactly as the plant applies a command
    inside its limits (the callers bound the command instead of clipping it); ``bias`` adds to the wheel angle
    and ``gain`` scales the speed; ``rig`` is the rig vector (:func:`rig_values`). With ``geometry`` the lengths are a
    further input ``lengths[2]`` = (hitch offset, trailer wheelbase) that replaces the rig's (an estimate beside
    the rig believed, :func:`with_lengths`); with ``dt`` None the period is a last input ``dt``.
    """
    x, rig, lengths, period = ca.SX.sym("x", 4), rig_symbol(), ca.SX.sym("lengths", 2), ca.SX.sym("dt")
    steer, v, cmd, bias, gain = (ca.SX.sym(n) for n in ("steer", "v", "steer_cmd", "bias", "gain"))
    p = with_lengths(rig_from(rig), lengths) if geometry else rig_from(rig)
    x_next, _ = advance(tuple(x[i] for i in range(4)), steer, v, cmd, period if dt is None else dt, substeps, p,
                        casadi_math(), speed_gain=gain, wheel_offset=bias, limits=False)
    inputs, names = [x, steer, v, cmd, bias, gain, rig], ["x", "steer", "v", "steer_cmd", "bias", "gain", "rig"]
    if geometry:
        inputs, names = inputs + [lengths], names + ["lengths"]
    if dt is None:
        inputs, names = inputs + [period], names + ["dt"]
    return ca.Function("F", inputs, [ca.vertcat(*x_next)], names, ["x_next"])


def with_lengths(p: VehicleParams, lengths) -> VehicleParams:
    """``p`` with its hitch offset and trailer wheelbase from ``lengths[2]`` (CasADi symbols or numbers): the model's
    lines only do arithmetic with them, so the same code builds a graph with the lengths as inputs."""
    return dataclasses.replace(p, hitch_offset=lengths[0], trailer_wheelbase=lengths[1])


def plant_function(p: VehicleParams, dt: float, substeps: int, steer_lag: float = 0.0) -> ca.Function:
    """One period of the plant, limits applied: ``P(z[5], u[2], gain, offset, rate[4]) -> z+[5]`` with ``z = (x,
    steer)``, the speed scaled by ``gain``, ``offset`` added to the wheel angle and ``rate`` to the state rates
    (:func:`stack.core.rig.advance` evaluated by CasADi: some fifty times faster than on numpy scalars)."""
    z, u, gain, offset, rate = (ca.SX.sym(n, k) for n, k in (("z", 5), ("u", 2), ("gain", 1), ("offset", 1),
                                                             ("rate", 4)))
    x_next, steer_next = advance(tuple(z[i] for i in range(4)), z[4], u[0], u[1], dt, substeps, p, casadi_math(),
                                 speed_gain=gain, wheel_offset=offset, rate=tuple(rate[i] for i in range(4)),
                                 steer_lag=steer_lag)
    return ca.Function("plant", [z, u, gain, offset, rate], [ca.vertcat(*x_next, steer_next)])


def replay_function(p: VehicleParams, dt: float, substeps: int, steps: int) -> ca.Function:
    """The plant's replay of ``steps`` commands, limits applied, nothing disturbing it: ``R(z0[5], u[2, steps])
    -> z[5, steps]`` with ``z = (x, steer)`` after each period (one call instead of a Python loop over periods)."""
    z, u = ca.SX.sym("z", 5), ca.SX.sym("u", 2)
    undisturbed = ca.Function("step", [z, u], [plant_function(p, dt, substeps)(z, u, 1.0, 0.0, ca.DM.zeros(4))])
    return undisturbed.mapaccum("replay", steps)


def soft_min(values, shift, sharpness: float):
    """``shift - log(sum(exp(-k (v - shift)))) / k``: a smooth lower bound of ``min(values)``, within ln(n)/k."""
    return shift - ca.log(sum(ca.exp(-sharpness * (v - shift)) for v in values)) / sharpness


def soft_min_np(values: np.ndarray, sharpness: float) -> np.ndarray:
    """:func:`soft_min` over the last axis in numpy (shifted by the true minimum, so it never overflows)."""
    m = values.min(axis=-1)
    return m - np.log(np.exp(-sharpness * (values - m[..., None])).sum(axis=-1)) / sharpness
