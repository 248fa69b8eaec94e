"""The safety layer: each tick, can the rig still stop clear if it takes this command? If not, slow it or stop.

The check is a braking-distance invariant. Taking the command means one more period at its speed and then, at
the worst, a ramp down at ``SafetyConfig.deceleration``. The layer sweeps the believed bodies over that distance
plus ``reach`` (:mod:`stack.safety.sweep`), from a pose with the measurement noise averaged down
(:class:`~stack.safety.pose_filter.CarriedMean`), with the trailer grown by how far its true geometry may be
from the believed one (:func:`widened`), and both bodies by how far the pose may be off (``noise_sigmas`` of its
standard deviation, which the spread of the measurements shows).

Where the sweep comes closer than ``stop_clearance`` to the map, the command's speed is lowered to one the rig
can stop from short of that place (a slow-down zone, as Nav2's collision monitor has). Where even a creep would
not stop short, or where the rig is inside the stop clearance already and the command does not lead away (a rig
driving away from a wall it stands near is let go; one driving along it is not), the command is replaced by the
ramp: the speed falls by ``deceleration * period`` a tick, the steer holds. When the ramp reaches zero the rig
stands, and the loop replans from there (:meth:`SafetyLayer.resume` once a plan is adopted).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from stack.core.config import SafetyConfig
from stack.core.footprint import body_polygons
from stack.core.footprint_kernels import polygons_clearance
from stack.core.moving import touched
from stack.core.records import GeometryEstimate, Stop
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, bounds_clearance
from stack.safety.pose_filter import CarriedMean
from stack.safety.rollouts import HeldPath
from stack.safety.sweep import along, car_reach, held, speed_within, stopping_distance, trailer_reach
from stack.safety.sweep_kernels import moved_along

APPROACH_TOLERANCE = 0.005
"""[m] Below the stop clearance a sweep is let go only when it leads away: it never comes this much closer than
the rig is now, and each of its paths ends this much further off (less is what a prediction's own wiggle from a
noisy measurement amounts to)."""
NEAR = 1.0
"""[m] Obstacles further than this from where the swept bodies are do not enter the check; clearances are capped
here (far above any stop clearance)."""
LEAVE_LOOK = 0.3
"""[m] Inside the stop clearance, how far ahead the tracker's intent must open up for the rig to drive on."""
CREEP_SPEED = 0.05
"""[m/s] Below this a slowed command is not worth sending: the layer stops instead (and the loop replans)."""
BODIES = ("car", "trailer")


@dataclass(frozen=True, slots=True)
class Verdict:
    """The layer's answer to one tick's command."""

    u: np.ndarray
    """``[2]`` the command to send: the proposed one, or a step of the stop's ramp."""
    clearance: float
    """The least clearance of the swept bodies [m]; a lower bound of it where the rig was too far from the map for
    the sweep to matter (inf when there was nothing to check)."""
    stop: Stop | None = None
    """The stop this tick began, None when it began none."""
    limited: bool = False
    """True when the command's speed was lowered to one the rig can stop from in the room the sweep leaves."""


def widened(p: VehicleParams, sigma: float, hitch: float, shift: float = 0.0) -> VehicleParams:
    """The believed rig with its trailer body grown to cover where the true one may be, when the true trailer axle
    lies ``shift`` behind the believed one along the trailer, give or take ``sigma`` (at ``|hitch|`` up to
    ``hitch``).

    Along the trailer the error is the hitch offset's and the trailer wheelbase's together: the body is ``shift``
    further back, and may be ``sigma`` further back or forward from there, so its rear grows by ``shift + sigma``
    and its front by ``sigma - shift`` (shrinks, where the estimate knows it is further back). Across it only the
    hitch offset's share (taken as half) moves it, and only by the sine of the hitch angle, since the hitch point
    moves along the car's axis.
    """
    if sigma <= 0.0 and shift == 0.0:
        return p
    across = 0.5 * (abs(shift) + sigma) * math.sin(min(hitch, 0.5 * math.pi))
    return dataclasses.replace(p, trailer_front=max(p.trailer_front + sigma - shift, 0.0),
                               trailer_rear=p.trailer_rear + shift + sigma, trailer_width=p.trailer_width + 2.0 * across)


def point_speed(p: VehicleParams) -> float:
    """How fast any point of either body moves at most, per unit speed of the car's rear axle.

    A car point ``r`` from the rear axle moves at most ``1 + r k`` times as fast, ``k`` the sharpest curvature
    the steering allows. The hitch point moves at most ``1 + |L_H| k`` times as fast, the trailer turns about it
    at most that speed over ``L_T``, so a trailer point ``r`` from the hitch moves at most ``(1 + |L_H| k)
    (1 + r / L_T)`` times as fast.
    """
    k = math.tan(p.max_steer) / p.wheelbase
    car = 1.0 + k * math.hypot(max(p.wheelbase + p.front_overhang, p.rear_overhang), 0.5 * p.width)
    arm = math.hypot(max(abs(p.trailer_wheelbase - p.trailer_front), p.trailer_wheelbase + p.trailer_rear),
                     0.5 * p.trailer_width)
    return max(car, (1.0 + abs(p.hitch_offset) * k) * (1.0 + arm / p.trailer_wheelbase))


class SafetyLayer:
    """The supervisor of one run; see the module docstring. Its state is the stop in progress, if any."""

    def __init__(self, cfg: SafetyConfig, vehicle: VehicleParams, checker: FootprintChecker, period: float) -> None:
        """``vehicle``: the rig as the stack believes it; ``checker``: the map's exact clearance of those bodies."""
        self._cfg = cfg
        self._vehicle = vehicle
        self._checker = checker
        self._period = period
        self._pose_filter = CarriedMean(vehicle, period, cfg.filter_ticks)
        self._held = HeldPath(vehicle)
        self._point_speed = point_speed(vehicle)
        self._widest_for: tuple[float, VehicleParams] | None = None
        self._widened: dict[tuple[float, int], VehicleParams] = {}
        self._margins = np.zeros(2)
        self._pose = np.full(4, np.nan)
        self._sent: np.ndarray | None = None
        self._ramp: np.ndarray | None = None
        self.stops: list[Stop] = []
        """Every stop so far, in order."""

    @property
    def vehicle(self) -> VehicleParams:
        """The rig as the layer believes it."""
        return self._vehicle

    @property
    def max_replans(self) -> int:
        """How many times a run may replan after a stop (``safety.max_replans``)."""
        return self._cfg.max_replans

    @property
    def stopping(self) -> bool:
        """True while a stop is in progress (the layer, not the controller, commands the rig)."""
        return self._ramp is not None

    @property
    def standing(self) -> bool:
        """True once the stop's ramp has reached zero and the rig has stood still for a tick."""
        return self._ramp is not None and self._ramp[0] == 0.0 and self._sent is not None and self._sent[0] == 0.0

    def observe(self, measured: np.ndarray) -> np.ndarray:
        """Fold in this tick's measurement; the pose the checks use now ``[4]``."""
        self._pose = self._pose_filter.update(measured, self._sent)
        self._margins = self._noise_margins()
        return self._pose

    def ramp(self) -> np.ndarray:
        """The next command of the stop in progress."""
        assert self._ramp is not None, "no stop in progress"
        v = float(self._ramp[0])
        self._ramp = np.array([np.sign(v) * max(abs(v) - self._cfg.deceleration * self._period, 0.0),
                               self._ramp[1]])
        return self.sent(self._ramp)

    def check(self, t: float, u: np.ndarray, predicted: np.ndarray | None,
              length_uncertainty: float | None = None, geometry: GeometryEstimate | None = None) -> Verdict:
        """Let the proposed command ``u`` through, slow it, or begin a stop; ``predicted[N + 1, 4]`` is the
        tracker's prediction from this tick (None for a controller without one), ``length_uncertainty`` how far
        the true trailer axle may lie from the believed one along the trailer [m] (an observer's; None: the prior,
        ``safety.length_uncertainty``). With an observer's ``geometry`` the trailer is where its estimate puts it,
        give or take two of its sigmas, instead (``length_uncertainty`` is then not used)."""
        cfg = self._cfg
        x = self._pose
        if not np.all(np.isfinite(x)):
            return Verdict(self.sent(u), np.inf)
        distance = stopping_distance(float(u[0]), self._period, cfg.deceleration) + cfg.reach
        sigma = cfg.length_uncertainty if length_uncertainty is None else length_uncertainty
        shift = 0.0
        if geometry is not None and geometry.axle_std > 0.0:  # an observer that estimates the lengths
            v = self._vehicle
            # Rounded, the shift to the millimetre and the spread up to it, so the bodies built for one tick serve
            # the next ones (the estimate moves by less than that from tick to tick).
            shift = round(geometry.hitch_offset + geometry.trailer_wheelbase - v.hitch_offset - v.trailer_wheelbase, 3)
            sigma = math.ceil(1e3 * (2.0 * geometry.axle_std + 0.0005)) / 1e3
        spread = (sigma, shift)
        # Most ticks the rig is further from everything than any of its points can move over the sweep: one
        # clearance then settles it.
        now_clear = self._checker.polygon_clearance(body_polygons(x, self._widest(spread))) - self._margins
        bound = float(now_clear.min()) - self._point_speed * distance
        if bound >= cfg.stop_clearance:
            return Verdict(self.sent(u), bound)
        stopping = held(self._held, x, u, distance)
        # The prediction starts from the raw measurement: moved to start from the averaged pose.
        intent = predicted - predicted[0] + x if predicted is not None and np.all(np.isfinite(predicted)) else None
        # Next, how far the bodies actually move along both paths: near the map, most ticks still pass here.
        widest = self._widest(spread)
        moved = moved_along(x, stopping[0], intent if intent is not None else np.zeros((0, 4)), distance,
                            widest.hitch_offset, car_reach(widest), trailer_reach(widest))
        bound = float(now_clear.min()) - moved
        if bound >= cfg.stop_clearance:
            return Verdict(self.sent(u), bound)
        paths = [stopping]
        if intent is not None:
            paths.append(along(intent, distance))
        swept = np.concatenate([states for states, _ in paths])
        travel = np.concatenate([s for _, s in paths])
        bodies = self._widened_for(spread, float(np.abs(swept[:, 2] - swept[:, 3]).max()))
        clear = self._clearance(swept, bodies)  # [M, 2]
        worst = clear.min(axis=1)
        least = float(worst.min())
        if least >= cfg.stop_clearance:
            return Verdict(self.sent(u), least)
        now = float(worst[0])
        starts = np.cumsum([0] + [len(s) for _, s in paths])
        if now < cfg.stop_clearance:
            # Inside the stop clearance already: only a command that leads away goes on. Stopping must not come
            # closer, and where the tracker means to go (the command held, without a prediction) must open up
            # within LEAVE_LOOK: at a creep the stopping distance is too short to tell.
            ahead = along(intent, LEAVE_LOOK)[0] if intent is not None else held(self._held, x, u, LEAVE_LOOK)[0]
            opens = self._clearance(ahead, bodies).min(axis=1)
            if least >= now - APPROACH_TOLERANCE and opens.min() >= now - APPROACH_TOLERANCE \
                    and opens[-1] >= now + APPROACH_TOLERANCE:
                return Verdict(self.sent(u), least)
            room = 0.0
        else:
            # Up to the last sample short of the first one that comes too close: never beyond where it does.
            room = min(float(travel[a + int(np.argmax(worst[a:b] < cfg.stop_clearance)) - 1])
                       for a, b in zip(starts[:-1], starts[1:]) if worst[a:b].min() < cfg.stop_clearance) - cfg.reach
        # Slower, the rig needs less room to stop: as fast as stops short of where the sweep comes too close.
        limit = speed_within(room, self._period, cfg.deceleration)
        last = self._sent if self._sent is not None else np.array([0.0, float(u[1])])
        slowest = max(abs(float(last[0])) - cfg.deceleration * self._period, 0.0)
        if limit >= max(slowest, CREEP_SPEED):
            return Verdict(self.sent(np.array([math.copysign(limit, float(u[0])), float(u[1])])), least,
                           limited=True)
        k = int(np.argmin(worst))
        body = int(np.argmin(clear[k]))
        ahead = float(travel[k])
        stop = Stop(t, least, ahead, f"the {BODIES[body]} would come {least:.3f} m from "
                                     f"{self._nearest(swept[k], least)} within {ahead:.2f} m (below "
                                     f"safety.stop_clearance {cfg.stop_clearance:.3f} m)")
        self.stops.append(stop)
        self._ramp = np.array([float(last[0]), float(u[1])])
        return Verdict(self.ramp(), least, stop)

    def _widened_for(self, sigma: tuple[float, float], hitch: float) -> VehicleParams:
        """:func:`widened` for ``sigma = (spread, shift)`` at the hitch rounded up to the next degree, kept for the
        next ticks."""
        key = (sigma, min(int(math.ceil(math.degrees(hitch))), 90))
        if key not in self._widened:
            if len(self._widened) > 256:  # a new uncertainty each tick (an observer's) would grow it without end
                self._widened.clear()
            self._widened[key] = widened(self._vehicle, sigma[0], math.radians(key[1]), sigma[1])
        return self._widened[key]

    def _widest(self, sigma: tuple[float, float]) -> VehicleParams:
        """The bodies :func:`widened` for ``sigma = (spread, shift)`` at the largest hitch the rig may have (kept for
        the next tick)."""
        if self._widest_for is None or self._widest_for[0] != sigma:
            self._widest_for = (sigma, widened(self._vehicle, sigma[0], self._vehicle.max_hitch, sigma[1]))
        return self._widest_for[1]

    def _clearance(self, states: np.ndarray, bodies: VehicleParams) -> np.ndarray:
        """``[M, 2]`` each body's exact clearance at ``states[M, 4]`` with the ``bodies`` given, less its noise
        margin.

        Only the obstacles whose bounding circles come within :data:`NEAR` of the outlines' bounding box enter:
        a farther one cannot be nearest where it matters (what is further off than that passes anyway), and a
        map of many (an image's blocked pixels) would otherwise cost each tick as much as all of them.
        """
        c = self._checker
        polys = np.ascontiguousarray(body_polygons(states, bodies).reshape(-1, 4, 2))
        lo, hi = polys.reshape(-1, 2).min(axis=0), polys.reshape(-1, 2).max(axis=0)
        centre, radius = 0.5 * (lo + hi), 0.5 * float(np.hypot(*(hi - lo)))
        near = np.linalg.norm(c.centres - centre, axis=1) - c.radii <= radius + NEAR if len(c.radii) else \
            np.zeros(0, dtype=bool)
        clear = polygons_clearance(polys, np.asarray(c.world.bounds, dtype=float), c.padded[near], c.counts[near])
        return np.minimum(clear.reshape(len(states), 2), NEAR) - self._margins

    @property
    def noise_margins(self) -> np.ndarray:
        """``[2]`` how far the car's and the trailer's corners may be from where this tick's pose puts them [m]
        (:meth:`_noise_margins`)."""
        return self._margins

    def _noise_margins(self) -> np.ndarray:
        """``[2]`` how far the car's and the trailer's corners may be from where the pose puts them [m]:
        ``noise_sigmas`` standard deviations of the pose, through each body's lever arms (the car's corners about
        its rear axle; the trailer's through the hitch offset and then about the hitch)."""
        cfg, p = self._cfg, self._vehicle
        if cfg.noise_sigmas <= 0.0:
            return np.zeros(2)
        std = self._pose_filter.pose_std
        position = float(np.sqrt(0.5 * (std[0] ** 2 + std[1] ** 2)))  # along any one direction
        car_arm = math.hypot(max(p.wheelbase + p.front_overhang, p.rear_overhang), 0.5 * p.width)
        trailer_arm = math.hypot(p.trailer_wheelbase + p.trailer_rear, 0.5 * p.trailer_width)  # from the hitch
        car = math.hypot(position, std[2] * car_arm)
        trailer = math.sqrt(position ** 2 + (std[2] * p.hitch_offset) ** 2 + (std[3] * trailer_arm) ** 2)
        return cfg.noise_sigmas * np.array([car, trailer])

    def _nearest(self, x: np.ndarray, least: float) -> str:
        """What the bodies at ``x[4]`` are nearest to: 'the map edge' or ``map.obstacles[i]``."""
        world = self._checker.world
        edge = float(bounds_clearance(body_polygons(x, self._vehicle), world.bounds).min())
        if edge <= least + 1e-9 or not len(world.obstacles):
            return "the map edge"
        return touched(x, self._vehicle, world.obstacles, (), np.zeros(0))

    def resume(self) -> None:
        """The stop is over (a new plan is adopted): the controller commands again from the next tick."""
        self._ramp = None

    def sent(self, u: np.ndarray) -> np.ndarray:
        """Note ``u`` as the command sent this tick (the pose filter carries the measurements through it)."""
        self._sent = np.asarray(u, dtype=float).copy()
        return self._sent
