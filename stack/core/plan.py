"""What a planner returns: a sampled path with its inputs, the explored tree and statistics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

REST_SPEED = 1e-6
"""A speed at or below this [m/s] is rest: an optimiser's solution sits within its tolerance of a zero bound."""


def gears_of(speed: np.ndarray) -> np.ndarray:
    """``[N]`` the gear of each speed: +1 forward, -1 reverse, 0 at rest (|v| <= :data:`REST_SPEED`)."""
    speed = np.asarray(speed, dtype=float)
    return np.where(np.abs(speed) > REST_SPEED, np.sign(speed), 0).astype(np.int8)


def cusp_samples(gear: np.ndarray) -> np.ndarray:
    """Indices of the samples where the rig arrives at a change of gear: the sample after the last one driven in
    the old gear (rests in between belong to neither leg). ``gear[k]`` is the gear from sample k to k + 1."""
    moving = np.flatnonzero(gear != 0)
    turn = np.flatnonzero(gear[moving[1:]] != gear[moving[:-1]])
    return moving[turn] + 1


def leg_gears(gear: np.ndarray) -> np.ndarray:
    """``[L]`` the gear of each leg (a run of one gear between changes, rests ignored); ``[0]`` when it never
    moves."""
    moving = gear[gear != 0].astype(int)
    if len(moving) == 0:
        return np.zeros(1, dtype=int)
    return moving[np.r_[0, np.flatnonzero(moving[1:] != moving[:-1]) + 1]]


@dataclass(frozen=True, slots=True)
class ExploredTree:
    """Every motion primitive the search simulated, for drawing (the paper's Fig. 11)."""

    trailer_xy: np.ndarray
    """``[P, S, 2]`` trailer axle positions along each primitive."""
    rear_xy: np.ndarray
    """``[P, S, 2]`` car rear-axle positions along each primitive."""
    collided: np.ndarray
    """``[P]`` True where the primitive was rejected by the collision or safety checks."""


@dataclass(frozen=True, slots=True)
class PlanStats:
    """How the search went."""

    algorithm: str
    """Which planner ran."""
    reason: str
    """'found', or why not: 'unreachable', 'budget', 'start_in_collision', 'goal_in_collision'."""
    expansions: int
    """Nodes expanded."""
    generated: int
    """Primitives simulated."""
    planning_time_s: float
    """Wall time spent planning [s]."""


@dataclass(frozen=True, slots=True)
class RefineStats:
    """How the trajectory refinement went."""

    refined: bool
    """True when the plan is the refined trajectory; False when it is the search path."""
    reason: str
    """'refined', or why the search path was kept."""
    time_s: float
    """Wall time of the refinement [s], building its solver included."""
    iterations: int
    """IPOPT iterations."""
    build_s: float = 0.0
    """Of ``time_s``, the time spent building (or compiling) the solver for this plan's shape [s]; 0 when it was
    already built (or loaded from the compiled cache in milliseconds)."""


@dataclass(frozen=True, slots=True)
class Plan:
    """A planned path sampled at a fixed period; row k's inputs hold from ``t[k]`` to ``t[k+1]``."""

    t: np.ndarray
    """``[N]`` time [s]."""
    x: np.ndarray
    """``[N, 4]`` states (x_r, y_r, psi1, psi2)."""
    u: np.ndarray
    """``[N, 2]`` inputs (v_r, delta_f) held from t[k] to t[k+1]; the last row has zero speed. A search path's
    delta_f is the wheel angle over the sample; a refined plan's the actuator command it ramps to."""
    gear: np.ndarray
    """``[N]`` -1 reverse, +1 forward, 0 at rest (the last row)."""
    explored: ExploredTree
    """The search tree."""
    stats: PlanStats
    """Search statistics."""
    steer: np.ndarray | None = None
    """``[N]`` the steering actuator's angle at each sample (a refined plan); None: the search's inputs are wheel
    angles held over each sample, and the actuator starts at ``u[0, 1]``."""
    refine: RefineStats | None = None
    """How the refinement went (None when it was not asked for)."""
    search: "Plan | None" = None
    """The search path a refined plan came from."""

    @property
    def initial_steer(self) -> float:
        """The actuator angle the plan starts from [rad]."""
        return float(self.steer[0]) if self.steer is not None else float(self.u[0, 1])

    @property
    def dt(self) -> float:
        """Sampling period [s]."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.0

    @property
    def refinement_status(self) -> str:
        """One line every output shows of the plan: ``refined``, or that it is the search path and why, so that
        no one mistakes an unrefined plan (with its steering jumps) for a refined one."""
        if self.refine is None:
            return "search path (refinement not asked for)"
        if self.refine.refined:
            return "refined"
        return f"search path, NOT REFINED ({self.refine.reason})"


class PlanningFailed(Exception):
    """No plan: the reason (see :class:`PlanStats`), the statistics and what was explored."""

    def __init__(self, stats: PlanStats, explored: ExploredTree):
        self.stats, self.explored = stats, explored
        super().__init__(f"{stats.algorithm} planner: {stats.reason} after {stats.expansions} expansions "
                         f"in {stats.planning_time_s:.2f} s")

    @property
    def reason(self) -> str:
        """Why planning failed."""
        return self.stats.reason
