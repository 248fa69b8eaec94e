"""One realisation of every disturbance, drawn up front from the run's seed.

Both runs of a scenario (open-loop replay and feedback) index the same arrays by tick, so they meet
exactly the same reality and their difference is the controller's doing.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.config import DisturbanceConfig, SensorsConfig
from stack.core.kinematics import state_from_trailer, trailer_axle
from stack.core.vehicle import VehicleParams
from stack.sim.plant import TickInput


@dataclass(frozen=True, slots=True)
class Realisation:
    """Per-tick disturbance samples for ``ticks`` control periods."""

    steer_bias: float
    """Constant offset of the delivered wheel angle [rad]."""
    speed_scale: float
    """Delivered speed = commanded * speed_scale."""
    steer_noise: np.ndarray
    """``[K]`` white noise on the delivered wheel angle [rad]."""
    yaw_rate_noise: np.ndarray
    """``[K]`` additive trailer yaw rate, held over each tick [rad/s]."""
    process_noise: np.ndarray
    """``[K, 4]`` random-walk increments added to the true state after each tick."""
    measurement_noise: np.ndarray
    """``[K, 4]`` noise on the measured (x_r, y_r, psi1, hitch angle)."""
    push_tick: int
    """Tick at whose start the push is applied; -1 for none."""
    push: np.ndarray
    """``(dx, dy, dpsi2)`` of the push."""
    initial_offset: float
    """Sideways displacement of the start [m]."""
    initial_yaw_offset: float
    """Rotation of both bodies at the start [rad]."""
    hitch_bias: float = 0.0
    """The hitch sensor's constant offset, measured minus true [rad]."""
    trailer_noise: np.ndarray | None = None
    """``[K, 3]`` noise on the trailer GNSS fixes (x_t, y_t, psi2); None without the sensor."""
    trailer_every: int = 0
    """A trailer fix every this many ticks, from tick 0 (0: none)."""

    def trailer_fix(self, x: np.ndarray, p: VehicleParams, k: int) -> np.ndarray | None:
        """The trailer GNSS fix ``(x_t, y_t, psi2)`` at tick ``k`` of the true state ``x`` of the rig ``p`` (the
        simulated one), or None when the sensor gives none at that tick."""
        if self.trailer_every <= 0 or self.trailer_noise is None or k % self.trailer_every:
            return None
        t = trailer_axle(np.asarray(x, dtype=float), p)
        return np.array([t[0], t[1], x[3]]) + self.trailer_noise[k]

    def tick_input(self, k: int) -> TickInput:
        """What acts on the plant over tick ``k`` besides the command: the steering bias and noise, the speed scale,
        the trailer's slip as a yaw-rate disturbance."""
        rate = np.zeros(4)
        rate[3] = self.yaw_rate_noise[k]
        return TickInput(self.steer_bias + self.steer_noise[k], self.speed_scale, rate)

    def measure(self, x: np.ndarray, k: int) -> np.ndarray:
        """What the sensors give at tick ``k`` of the true state ``x``: the car's pose, and the trailer's yaw as
        the car's measured yaw less the measured hitch angle (bias and noise in it)."""
        n = self.measurement_noise[k]
        psi1 = x[2] + n[2]
        hitch = x[2] - x[3] + self.hitch_bias + n[3]
        return np.array([x[0] + n[0], x[1] + n[1], psi1, psi1 - hitch])

    @property
    def ticks(self) -> int:
        """Number of ticks drawn."""
        return len(self.steer_noise)

    def initial_state(self, planned_start: np.ndarray, p: VehicleParams) -> np.ndarray:
        """The true start: the planned one moved sideways (left of the trailer) and rotated."""
        t = trailer_axle(planned_start, p)
        psi2 = planned_start[3]
        hitch = planned_start[2] - planned_start[3]
        x_t = t[0] - np.sin(psi2) * self.initial_offset
        y_t = t[1] + np.cos(psi2) * self.initial_offset
        return state_from_trailer(x_t, y_t, psi2 + self.initial_yaw_offset, hitch, p)


STREAMS = ("steer_noise", "trailer_yaw_rate_noise", "process_noise", "measurement_noise", "trailer_pose_noise")
"""The random kinds, each drawn from its own child of the run's seed, in this order of ``SeedSequence.spawn``."""


def realise(cfg: DisturbanceConfig, ticks: int, control_period: float, seed: np.random.SeedSequence,
            sensors: SensorsConfig = SensorsConfig()) -> Realisation:
    """Draw every random disturbance and measurement noise for ``ticks`` ticks.

    Each kind has its own generator spawned from ``seed``, so switching one kind off (or changing its
    spread) leaves every other kind's samples as they were for the same seed.
    """
    rngs = dict(zip(STREAMS, (np.random.default_rng(s) for s in seed.spawn(len(STREAMS)))))
    std_process = np.array([cfg.process_noise_position] * 2 + [cfg.process_noise_yaw] * 2)
    pose, hitch = sensors.car_pose, sensors.hitch_angle
    std_measure = np.array([pose.position_noise] * 2 + [pose.yaw_noise, hitch.noise])
    steer_noise = rngs["steer_noise"].normal(0.0, 1.0, ticks) * cfg.steer_noise
    yaw_rate = rngs["trailer_yaw_rate_noise"].normal(0.0, 1.0, ticks) * cfg.trailer_yaw_rate_noise
    process = rngs["process_noise"].normal(0.0, 1.0, (ticks, 4)) * std_process
    measure = rngs["measurement_noise"].normal(0.0, 1.0, (ticks, 4)) * std_measure
    gnss = sensors.trailer_pose
    every = max(1, int(round(1.0 / (gnss.rate * control_period)))) if gnss.rate > 0.0 else 0
    trailer = rngs["trailer_pose_noise"].normal(0.0, 1.0, (ticks, 3)) * np.array([gnss.position_noise] * 2 +
                                                                                 [gnss.yaw_noise]) if every else None
    if trailer is not None:
        trailer.setflags(write=False)
    push_tick = int(round(cfg.push.time / control_period)) if cfg.push.time >= 0 else -1
    arrays = (steer_noise, yaw_rate, process, measure)
    for a in arrays:
        a.setflags(write=False)
    return Realisation(cfg.steer_bias, 1.0 + cfg.speed_scale_error, *arrays, push_tick,
                       np.array([cfg.push.dx, cfg.push.dy, cfg.push.dyaw]), cfg.initial_offset,
                       cfg.initial_yaw_offset, hitch.bias, trailer, every)
