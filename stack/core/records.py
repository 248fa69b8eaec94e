"""What flows through the closed loop each tick, and the interfaces of controllers and sinks."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

import numpy as np

from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class GeometryEstimate:
    """The observer's belief of the rig's lengths and its hitch sensor, each with its standard deviation."""

    hitch_offset: float
    """L_H [m]."""
    trailer_wheelbase: float
    """L_T [m]."""
    hitch_bias: float
    """Measured minus true hitch angle [rad]."""
    hitch_offset_std: float
    trailer_wheelbase_std: float
    hitch_bias_std: float
    axle_std: float
    """Standard deviation of ``L_H + L_T``, the straight rig's rear-axle-to-trailer-axle distance [m] (the two
    lengths' errors are correlated, so this is not the root sum of their squares)."""

    def vehicle(self, believed: VehicleParams) -> VehicleParams:
        """``believed`` with the estimated lengths."""
        return replace(believed, hitch_offset=self.hitch_offset, trailer_wheelbase=self.trailer_wheelbase)

    def row(self) -> np.ndarray:
        """The estimate as a row of :data:`GEOMETRY_COLUMNS`."""
        return np.array([getattr(self, c) for c in GEOMETRY_COLUMNS])


GEOMETRY_COLUMNS = ("hitch_offset", "trailer_wheelbase", "hitch_bias", "hitch_offset_std", "trailer_wheelbase_std",
                    "hitch_bias_std", "axle_std")
"""A geometry estimate's fields as the columns of :attr:`RunResult.geometry` [m, m, rad, m, m, rad, m]."""


@dataclass(frozen=True, slots=True)
class Diagnostics:
    """What a controller reports besides its command."""

    solve_ms: float = 0.0
    """Wall time of the step's optimisation [ms] (0 for controllers that do not optimise)."""
    iterations: int = 0
    """Solver iterations."""
    status: str = "ok"
    """Solver status text ('ok' when converged)."""
    failed: bool = False
    """True when the solve failed and a fallback command was applied."""
    predicted: np.ndarray | None = None
    """``[N + 1, 4]`` predicted states over the horizon, when there is one."""
    reference: np.ndarray | None = None
    """``[N + 1, 4]`` the reference window the controller tracked, when there is one."""
    bias_estimate: float = 0.0
    """Estimated steering bias [rad] (offset-free tracking), 0 when not estimated."""
    abort: bool = False
    """True when the controller gave up (too many failed solves in a row): the run ends as controller_failure."""
    clearance_slack: float = 0.0
    """The largest amount by which the predicted horizon misses its clearance margin [m] (0: it keeps it)."""
    yielding: bool = False
    """True when the reference waited this tick for a moving obstacle in its way."""
    geometry: GeometryEstimate | None = None
    """The observer's estimate of the rig's lengths and hitch sensor this tick (None without one)."""
    geometry_uncertainty: float | None = None
    """How far the true trailer axle may lie from the believed one along the trailer [m], an observer's estimate
    (None without one: the safety layer then widens by its prior, ``safety.length_uncertainty``)."""


@dataclass(frozen=True, slots=True)
class ControlOutput:
    """A controller's command for one control period."""

    u: np.ndarray
    """``[2]`` commanded (v_r, delta_f)."""
    diagnostics: Diagnostics = field(default_factory=Diagnostics)
    """Solver and estimator diagnostics."""


class Controller(Protocol):
    """Anything that maps a measured state to a command."""

    def step(self, t: float, measured: np.ndarray) -> ControlOutput:
        """The command to apply from ``t`` for one control period, given the measured state ``[4]``."""
        ...


@runtime_checkable
class Retargetable(Controller, Protocol):
    """A controller that can take a new reference mid-run (the loop's replanning needs one)."""

    def retarget(self, reference) -> None:
        """Track ``reference`` (a stack.core.reference.Reference) from the next step on."""
        ...


@runtime_checkable
class TrailerObserving(Controller, Protocol):
    """A controller that takes trailer pose fixes (a GNSS receiver on the trailer) beside its measurements."""

    def observe_trailer(self, t: float, fix) -> None:
        """The fix ``(x_t, y_t, psi2)`` (numpy ``[3]``) taken at ``t``, before the step of the same tick."""
        ...


@dataclass(frozen=True, slots=True)
class Stop:
    """One stop the safety layer (stack.safety) made."""

    t: float
    """When it began [s] (the tick its ramp was first commanded)."""
    clearance: float
    """The least clearance of the swept bodies that set it off [m] (widened, as checked)."""
    travel: float
    """How far ahead along the sweep [m] of the car's rear axle that least clearance lies."""
    reason: str
    """What the sweep ran into, in words."""


@dataclass(frozen=True, slots=True)
class StepRecord:
    """One control tick of one run."""

    run: str
    """'open_loop' or 'closed_loop'."""
    k: int
    """Tick index from 0."""
    t: float
    """Simulation time at the start of the tick [s]."""
    x: np.ndarray
    """``[4]`` true state at ``t``."""
    x_measured: np.ndarray
    """``[4]`` what the controller saw."""
    u_command: np.ndarray
    """``[2]`` the controller's command."""
    u_applied: np.ndarray
    """``[2]`` what the actuators delivered (limits, bias, scale error and noise included), at ``t``."""
    x_reference: np.ndarray
    """``[4]`` the time-indexed reference state at ``t``."""
    e_ct: float
    """Signed trailer cross-track error to the planned path [m]."""
    e_yaw: float
    """Trailer yaw error to the planned path [rad]."""
    clearance: float
    """Exact footprint clearance of both bodies [m]."""
    diagnostics: Diagnostics
    """The controller's diagnostics for this tick."""
    replan: object = None
    """The plan adopted at this tick (a stack.core.plan.Plan, its times from this tick's), None when none was."""
    moving_clearance: float = float("inf")
    """Exact distance from the rig to the nearest moving obstacle [m] (inf when there are none)."""
    safety_clearance: float = float("inf")
    """The least clearance the safety layer's sweep of the believed bodies found this tick [m] (inf: unsupervised,
    or nothing checked)."""
    stopping: bool = False
    """True when the safety layer, not the controller, commanded this tick (a stop in progress)."""
    stop: Stop | None = None
    """The stop the safety layer began at this tick, None when it began none."""


@dataclass(frozen=True, slots=True)
class RunResult:
    """A finished run in struct-of-arrays form."""

    run: str
    """'open_loop' or 'closed_loop'."""
    t: np.ndarray
    """``[N]`` tick times [s]."""
    x: np.ndarray
    """``[N, 4]`` true states."""
    x_measured: np.ndarray
    """``[N, 4]`` measured states."""
    u_command: np.ndarray
    """``[N, 2]`` commands."""
    u_applied: np.ndarray
    """``[N, 2]`` applied inputs."""
    e_ct: np.ndarray
    """``[N]`` cross-track error [m]."""
    e_yaw: np.ndarray
    """``[N]`` yaw error [rad]."""
    clearance: np.ndarray
    """``[N]`` footprint clearance [m]."""
    solve_ms: np.ndarray
    """``[N]`` solve time per tick [ms]."""
    iterations: np.ndarray
    """``[N]`` solver iterations per tick."""
    failed: np.ndarray
    """``[N]`` solver failure per tick."""
    outcome: str
    """'goal', 'collision', 'jackknife', 'left_map', 'time_limit', 'controller_failure', 'stopped_safe' (the
    safety layer stopped the rig and no plan went on from there) or 'interrupted'."""
    replan_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Times at which the loop adopted a new plan [s]."""
    moving_clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """``[N]`` exact distance to the nearest moving obstacle [m] (inf without any; empty from older callers)."""
    yielding: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """``[N]`` whether the controller waited for a moving obstacle at each tick."""
    hit: str = ""
    """What a collision touched: a moving obstacle's name, ``map.obstacles[i]`` or 'the map edge' ('' otherwise)."""
    stops: tuple[Stop, ...] = ()
    """The safety layer's stops, in order."""
    stopped_reason: str = ""
    """Why a ``stopped_safe`` run could not go on ('' otherwise)."""
    safety_clearance: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """``[N]`` the safety layer's least swept clearance per tick [m] (inf unsupervised; empty from older callers)."""
    stopping: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=bool))
    """``[N]`` whether the safety layer commanded each tick."""
    geometry: np.ndarray = field(default_factory=lambda: np.zeros((0, len(GEOMETRY_COLUMNS))))
    """``[N, 7]`` the observer's estimate per tick, columns :data:`GEOMETRY_COLUMNS` (NaN where it has none)."""


class Sink(Protocol):
    """Receives everything a run produces, as it happens; the only code that writes run files.

    A sink may also have ``idle() -> bool``: deferred work, one short step per call, returning whether more is
    left. A sink process (:mod:`stack.sinks.sink_process`) calls it when no message is waiting; the loop never
    does, so a sink must not depend on it.
    """

    def begin(self, context: "RunContext") -> None:
        """Called once before the first run with the static scene."""
        ...

    def step(self, record: StepRecord) -> None:
        """Called every tick of every run."""
        ...

    def end_run(self, result: RunResult, metrics: dict) -> None:
        """Called when one run finishes (also when it was cut short)."""
        ...

    def close(self, metrics: dict) -> None:
        """Called once at the end, also after a failure or an interrupt; must leave valid files."""
        ...


@dataclass(frozen=True, slots=True)
class RunContext:
    """The static scene every sink gets once: scenario, map, plan and explored tree."""

    scenario_name: str
    """Scenario name."""
    seed: int
    """Disturbance seed."""
    resolved_yaml: str
    """The resolved scenario file text."""
    world: object
    """stack.core.world.World."""
    vehicle: object
    """stack.core.vehicle.VehicleParams: the rig the planner and the tracker believe in (the plan is drawn with it)."""
    rig: object
    """stack.core.vehicle.VehicleParams: the simulated rig (believed plus model error; the runs are drawn with it)."""
    grid: object
    """stack.core.grid.OccupancyGrid (binary map)."""
    inflated: object
    """stack.core.grid.OccupancyGrid (inflated by the larger half width)."""
    plan: object
    """stack.core.plan.Plan or None."""
    explored: object
    """stack.core.plan.ExploredTree."""
    goal: object
    """stack.core.config.Goal."""
    runs: tuple[str, ...]
    """Labels of the runs that will follow, in order."""
