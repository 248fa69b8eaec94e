"""The pose the safety layer checks: recent measurements averaged, each carried to now through the commands.

A trailer corner 4 m behind the car's axle moves about 1.7 cm (one sigma) with the default measurement noise
(1 cm on positions, 0.2 deg on the yaws): as much as the margins the layer guards. Averaging the last M
measurements divides that by sqrt(M); carrying each one forward through the commands applied since keeps the
average where the rig is now, not where it was M ticks ago. What the carrying gets wrong (a speed scale error, a
steering bias) grows with the age of a measurement, so M stays small: 5 ticks (0.5 s) by default. The spread of
the M measurements about their mean tells how noisy they are, so the layer knows how far to widen the bodies
without being told the sensors' noise (:attr:`CarriedMean.pose_std`).
"""

from __future__ import annotations

import numpy as np

from stack.core.angles import wrap_angle
from stack.core.vehicle import VehicleParams
from stack.safety.rollouts import Carry


NOISE_TICKS = 50
"""Ticks (5 s at the default period) over which the measurements' spread is averaged into :attr:`CarriedMean.pose_std`."""


class CarriedMean:
    """The mean of the last ``ticks`` measurements, each carried forward through the commands applied since."""

    def __init__(self, vehicle: VehicleParams, period: float, ticks: int) -> None:
        self._carry = Carry(vehicle, ticks)
        self._period = period
        self._ticks = ticks
        self._carried = np.zeros((0, 4))
        self._steer: float | None = None
        self._var: np.ndarray | None = None

    @property
    def pose_std(self) -> np.ndarray:
        """``[4]`` the standard deviation of the pose's components, as the spread of the measurements it averages
        shows it (each measurement's over the root of their count; zeros until there are two)."""
        if self._var is None:
            return np.zeros(4)
        return np.sqrt(self._var / max(len(self._carried), 1))

    def update(self, measured: np.ndarray, u_prev: np.ndarray | None) -> np.ndarray:
        """The pose now ``[4]``, given this tick's ``measured`` state and the command ``u_prev`` applied over the last
        period (None at the first tick). A non-finite measurement is left out (the pose is then the carried
        mean alone, or NaN when there is nothing to carry)."""
        if u_prev is not None and len(self._carried):
            # The actuator ramps from where it was to the command over a period: on average half way.
            steer = float(u_prev[1]) if self._steer is None else 0.5 * (self._steer + float(u_prev[1]))
            self._carried = self._carry(self._carried, float(u_prev[0]), steer, self._period)
        if u_prev is not None:
            self._steer = float(u_prev[1])
        y = np.asarray(measured, dtype=float)
        if np.all(np.isfinite(y)):
            self._carried = np.vstack((self._carried[-(self._ticks - 1):] if self._ticks > 1 else
                                       np.zeros((0, 4)), y))
        if not len(self._carried):
            return np.full(4, np.nan)
        ref = self._carried[-1]
        offsets = self._carried - ref
        offsets[:, 2:] = wrap_angle(offsets[:, 2:])
        mean = offsets.mean(axis=0)
        if len(self._carried) > 1:
            # The spread of the carried measurements about their mean: the sensors' noise and what the carrying
            # gets wrong, averaged over about NOISE_TICKS ticks.
            var = ((offsets - mean) ** 2).sum(axis=0) / (len(self._carried) - 1)
            self._var = var if self._var is None else self._var + (var - self._var) / NOISE_TICKS
        return ref + mean
