"""Planning problem and tunables as frozen dataclasses; the scenario file maps onto these one to one."""

from __future__ import annotations

from dataclasses import dataclass

from stack.core.params import param


@dataclass(frozen=True, slots=True)
class StartPose:
    """Where the rig starts: trailer axle centre pose and hitch angle."""

    x: float = param(0.0, "trailer axle centre x [m]")
    y: float = param(0.0, "trailer axle centre y [m]")
    yaw: float = param(0.0, "trailer yaw psi2", deg=True, lo=-360.0, hi=360.0)
    hitch: float = param(0.0, "hitch angle psi1 - psi2", deg=True, lo=-170.0, hi=170.0)


@dataclass(frozen=True, slots=True)
class GoalTolerance:
    """How close the trailer must end to the goal pose."""

    position: float = param(0.3, "trailer axle centre distance [m]", lo=0.0, lo_open=True, hi=10.0)
    yaw: float = param(5.0, "trailer heading error", deg=True, lo=0.0, lo_open=True, hi=180.0)


@dataclass(frozen=True, slots=True)
class Goal:
    """Where the trailer must end: its axle centre pose."""

    x: float = param(0.0, "trailer axle centre x [m]")
    y: float = param(0.0, "trailer axle centre y [m]")
    yaw: float = param(0.0, "trailer yaw psi2", deg=True, lo=-360.0, hi=360.0)
    tolerance: GoalTolerance = param(GoalTolerance(), "goal region")


@dataclass(frozen=True, slots=True)
class PaperPlannerConfig:
    """The paper's Hybrid A* (Section IV, Table V)."""

    q_x: float = param(2.0, "Q[0,0], weight on trailer x error in eq. (12)", lo=0.0, hi=1e6)
    q_y: float = param(2.0, "Q[1,1], weight on trailer y error", lo=0.0, hi=1e6)
    q_yaw: float = param(3.0, "Q[2,2], weight on trailer yaw error [1/rad^2]", lo=0.0, hi=1e6)
    k_a: float = param(0.1, "K_A, cost per action taken, eq. (13)", lo=0.0, hi=1e6)
    step_time: float = param(1.0, "T, duration of one motion primitive [s]", lo=0.0, lo_open=True, hi=60.0)
    trailer_speed: float = param(-1.0, "V_T, trailer axle speed along a primitive [m/s] (negative: reverse)",
                                 lo=-10.0, hi=-0.01)
    centreline_spacing: float = param(0.05, "spacing of the reconstructed centre-line points [m]",
                                      lo=0.0, lo_open=True, hi=1.0)


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """Which planner runs and its budget."""

    algorithm: str = param("paper", "planner to run", choices=("paper",))
    sample_dt: float = param(0.1, "integration step and sampling period of plans [s]", lo=0.0, lo_open=True,
                             hi=1.0)
    max_expansions: int = param(20000, "node budget", lo=1, hi=10_000_000)
    time_budget: float = param(30.0, "wall-time budget [s]", lo=0.0, lo_open=True, hi=3600.0)
    paper: PaperPlannerConfig = param(PaperPlannerConfig(), "the paper's algorithm")
