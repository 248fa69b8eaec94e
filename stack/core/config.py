"""Planning problem and tunables as frozen dataclasses; the scenario file maps onto these one to one."""

from __future__ import annotations

import dataclasses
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
class RefineConfig:
    """Trajectory refinement after the search: one optimal control problem on the rig model (planner.refine)."""

    enabled: bool = param(True, "refine the search path into a trajectory the rig can drive (else use it as is)")
    clearance_margin: float = param(0.2, "soft clearance both bodies keep from the map where there is room [m]",
                                    lo=0.0, hi=2.0)
    clearance_floor: float = param(0.03, "hard minimum clearance of both bodies' exact footprints [m]", lo=0.0,
                                   hi=1.0)
    w_clearance: float = param(200.0, "price per metre of clearance below the margin, per stage", lo=0.0, hi=1e6)
    clearance_sharpness: float = param(250.0, "soft-min sharpness over a body's exact clearance terms [1/m] (reads "
                                              "low by ln(2)/this where two terms tie)", lo=1.0, hi=1e4)
    w_steer_rate: float = param(1.0, "weight on steering rate [s^2/rad^2]", lo=0.0, hi=1e6)
    w_accel: float = param(1.0, "weight on acceleration [s^4/m^2]", lo=0.0, hi=1e6)
    w_speed: float = param(0.5, "weight on speed away from the search's (progress) [s^2/m^2]", lo=0.0, hi=1e6)
    w_path: float = param(0.05, "weak pull of the trailer axle towards the search path [1/m^2]", lo=0.0, hi=1e6)
    w_hitch: float = param(1.0, "weight on the hitch angle [1/rad^2]: small angles keep an error in the hitch "
                                "geometry from moving the trailer sideways", lo=0.0, hi=1e6)
    goal_position: float = param(0.01, "the refined trailer axle ends this close to the goal [m]", lo=0.001,
                                 hi=10.0)
    goal_yaw: float = param(0.2, "and within this trailer heading error", deg=True, lo=0.01, hi=180.0)
    extra_time: float = param(1.0, "time beyond the search path's duration, to slow down and stop [s]", lo=0.0,
                              hi=60.0)
    substeps: int = param(2, "RK4 steps per period of the refinement's rig model", lo=1, hi=100)
    check_substeps: int = param(10, "RK4 steps per period of the replay that checks the result", lo=1, hi=1000)
    replay_tolerance: float = param(0.02, "the replay of the refined inputs (whose states become the plan) may leave "
                                          "the solution's states by this much [m, rad]", lo=0.0, hi=1.0)
    clearance_points: int = param(4, "obstacle vertices per body in the exact clearance rows (beside each corner's "
                                     "nearest obstacle)", lo=1, hi=50)
    margin_gain: float = param(0.1, "where the search path has less than the margin, ask this much more than it "
                                    "has [m]", lo=0.0, hi=2.0)
    hitch_margin: float = param(0.0, "the refined plan keeps its hitch this far inside the rig's limit (the smaller "
                                     "of max_hitch_deg and where the bodies touch; a plan that starts beyond it "
                                     "keeps its start's): the tracker's room to correct without a jackknife (5 deg "
                                     "for a rig larger than a car's, see the rig-scaled defaults)",
                                deg=True, lo=0.0, hi=45.0)
    linearisations: int = param(4, "solves at most, the clearance terms remade at each solution",
                                lo=1, hi=100)
    linearisation_tolerance: float = param(0.01, "solve again when a body's exact clearance falls short of what "
                                                 "the clearance terms promised by more than this [m]", lo=0.0, hi=1.0)
    max_iter: int = param(150, "IPOPT iteration cap per solve", lo=1, hi=100000)
    time_budget: float = param(30.0, "IPOPT wall-time cap per solve [s], a safety net (it makes results depend on the machine; "
                                     "max_iter is the deterministic cap); past it the search path is kept", lo=0.1,
                               hi=600.0)


@dataclass(frozen=True, slots=True)
class PlannerConfig:
    """Which planner runs, its budget, and the tunables of the default Hybrid A* (all in one place)."""

    algorithm: str = param("hybrid_astar", "planner to run: the complete Hybrid A* or the paper's",
                           choices=("hybrid_astar", "paper"))
    sample_dt: float = param(0.1, "integration step and sampling period of plans [s]", lo=0.0, lo_open=True,
                             hi=1.0)
    max_expansions: int = param(20000, "node budget", lo=1, hi=10_000_000)
    time_budget: float = param(30.0, "wall-time budget [s]", lo=0.0, lo_open=True, hi=3600.0)
    xy_resolution: float = param(0.3, "closed-set cell of the trailer axle position [m]", lo=0.01, hi=5.0)
    yaw_resolution: float = param(5.0, "closed-set cell of the trailer yaw", deg=True, lo=0.1, hi=90.0)
    hitch_resolution: float = param(5.0, "closed-set cell of the hitch angle", deg=True, lo=0.1, hi=90.0)
    primitives: int = param(7, "virtual-steer primitives per node (odd keeps the middle)", lo=3, hi=41)
    step_length: float = param(1.0, "trailer travel per primitive [m]", lo=0.1, hi=10.0)
    speed: float = param(1.0, "trailer speed magnitude along primitives [m/s]", lo=0.05, hi=5.0)
    steer_change_penalty: float = param(0.5, "cost per radian of virtual-steer change between primitives [m/rad]",
                                        lo=0.0, hi=1e4)
    steer_penalty: float = param(0.2, "cost per radian of virtual steer per metre [1/rad]", lo=0.0, hi=1e4)
    heuristic_weight: float = param(3.0, "inflation of the cost-to-go (1: within the octile grid's 8 % of a lower bound)",
                                    lo=1.0, hi=10.0)
    heuristic_clearance: float = param(0.9, "fraction of the trailer's inscribed radius about its axle (min of half "
                                            "width, trailer_rear, trailer_front) the 2-D heuristic keeps clear; "
                                            "capped so no state the search accepts is dropped", lo=0.0, hi=1.0)
    safety_margin: float = param(0.02, "clearance both bodies keep from obstacles during search [m]", lo=0.0,
                                 hi=2.0)
    clearance_target: float = param(0.3, "clearance the search pursues where there is room, at a price where there "
                                         "is none [m] (about twice the tracker's largest settled error)",
                                    lo=0.0, hi=5.0)
    clearance_weight: float = param(2.0, "cost per metre of travel in contact, falling quadratically to 0 at the "
                                         "target [m-equivalent/m]", lo=0.0, hi=1e4)
    recheck_substeps: int = param(5, "sub-steps per sample when the final path is re-checked", lo=1, hi=100)
    # 1 by default: on the perpendicular grid of bench/planner.py the median search took 105 expansions at 10 and
    # 8 at 1 (measured 2026-12-17); a connection that fails costs about one expansion.
    shot_every: int = param(1, "try a goal connection every this many expansions (1: at every one)", lo=1,
                            hi=100000)
    shot_radius: float = param(12.0, "and at every expansion within this distance of the goal [m]", lo=0.0,
                               hi=1e4)
    shot_steer_fraction: float = param(0.95, "goal connections turn at this fraction of the sharpest virtual "
                                              "steer the car can follow through a curvature jump", lo=0.1, hi=1.0)
    line_shot: bool = param(True, "also try a goal connection along the goal's centre line (pure pursuit of the "
                                   "trailer within the virtual steer its hitch admits) from nodes just before the goal")
    pull_shot: bool = param(True, "with both gears, also try a goal connection that pulls forward along the goal's "
                                  "line and reverses onto it, from trailers at the goal's depth once a search has "
                                  "expanded 300 nodes, and held back for up to 600 more while the search looks for "
                                  "a shorter way in (bounds the search; such a plan is longer by twice the pull)")
    goal_position: float = param(0.1, "goal connections must end this close (and within the scenario's "
                                      "tolerance) [m]", lo=0.001, hi=10.0)
    goal_yaw: float = param(2.0, "and within this trailer heading error", deg=True, lo=0.01, hi=180.0)
    allow_forward: bool = param(False, "both gears: forward primitives (the car leads), a Reeds-Shepp cost-to-go, a "
                                       "stop at each change of gear and a goal connection that pulls forward and "
                                       "reverses onto the goal's line, for starts that reverse alone cannot get from")
    forward_penalty: float = param(2.0, "cost multiplier on forward travel", lo=1.0, hi=100.0)
    gear_change_penalty: float = param(5.0, "cost of a change of gear [m]", lo=0.0, hi=1e4)
    car_discs: int = param(4, "discs covering the car body in the search's clearance pre-check", lo=1, hi=50)
    trailer_discs: int = param(3, "discs covering the trailer body in the search's clearance pre-check", lo=1, hi=50)
    paper: PaperPlannerConfig = param(PaperPlannerConfig(), "the paper's algorithm (algorithm: paper)")
    refine: RefineConfig = param(RefineConfig(), "trajectory refinement of the search path")


@dataclass(frozen=True, slots=True)
class ObserverConfig:
    """Noise model and limits of the tracker's model-error observer (a Kalman filter on steer bias and speed scale).

    Defaults are sized for 1 cm / 0.2 deg measurement noise.
    """

    position_noise: float = param(0.01, "measurement noise on positions, std [m]", lo=0.0, lo_open=True, hi=1.0)
    yaw_noise: float = param(0.2, "measurement noise on yaw angles, std", deg=True, lo=0.0, lo_open=True, hi=10.0)
    hitch_noise: float = param(0.2, "measurement noise on the hitch angle, std", deg=True, lo=0.0, lo_open=True,
                               hi=10.0)
    trailer_position_noise: float = param(0.02, "noise of a trailer GNSS fix's position, std [m] (with "
                                                "sensors.trailer_pose)", lo=0.0, lo_open=True, hi=1.0)
    trailer_yaw_noise: float = param(0.5, "noise of a trailer GNSS fix's heading, std", deg=True, lo=0.0,
                                     lo_open=True, hi=10.0)
    steer_lag: float = param(0.1, "the steering actuator's first-order lag as the observer models it [s]: what a "
                                  "power-steering actuator does (0: it reaches each command within the period, as "
                                  "the tracker's own model has it)", lo=0.0, hi=5.0)
    steer_noise: float = param(0.2, "unmodelled steering actuator change per tick, std", deg=True, lo=0.0, hi=10.0)
    process_position: float = param(0.003, "unmodelled position change per tick, std [m]", lo=0.0, hi=1.0)
    process_yaw: float = param(0.1, "unmodelled yaw change per tick (slip, yaw noise), std", deg=True, lo=0.0,
                               hi=10.0)
    bias_drift: float = param(0.5, "random-walk intensity of the bias [deg/sqrt(s)]: larger tracks faster and "
                                   "noisier", deg=True, lo=0.0, hi=20.0)
    speed_scale_drift: float = param(0.01, "random-walk intensity of the speed scale error [1/sqrt(s)]", lo=0.0,
                                     hi=1.0)
    initial_bias_std: float = param(3.0, "prior std of the bias", deg=True, lo=0.0, hi=30.0)
    initial_speed_scale_std: float = param(0.1, "prior std of the speed scale error", lo=0.0, hi=1.0)
    initial_hitch_offset_std: float = param(0.05, "prior std of the believed hitch offset [m]: what a tape measure "
                                                  "leaves (the axle line is hidden under the car)", lo=0.0, hi=1.0)
    initial_trailer_wheelbase_std: float = param(0.05, "prior std of the believed trailer wheelbase [m]", lo=0.0,
                                                 hi=1.0)
    initial_length_correlation: float = param(0.0, "prior correlation of the two lengths' errors (a calibration's: "
                                                   "a drive pins their sum down better than either)", lo=-1.0,
                                              hi=1.0)
    initial_hitch_offset_error: float = param(0.0, "where the hitch offset's estimate starts, minus vehicle's [m] (a "
                                                   "calibration's result; stack-run --calibration sets it)",
                                              lo=-1.0, hi=1.0)
    initial_trailer_wheelbase_error: float = param(0.0, "where the trailer wheelbase's estimate starts, minus "
                                                        "vehicle's [m]", lo=-1.0, hi=1.0)
    initial_hitch_bias: float = param(0.0, "where the hitch sensor's bias estimate starts", deg=True, lo=-10.0,
                                      hi=10.0)
    max_bias: float = param(10.0, "the bias estimate is clamped to +- this", deg=True, lo=0.0, hi=45.0)
    max_speed_scale: float = param(0.3, "the speed scale estimate is clamped to +- this", lo=0.0, hi=0.9)
    estimate_speed_scale: bool = param(True, "also estimate the speed scale error (otherwise it stays 0)")
    estimate_geometry: bool = param(True, "also estimate the hitch offset, the trailer wheelbase and the hitch "
                                          "sensor's bias, from the initial_* priors on")
    length_drift: float = param(0.0005, "random-walk intensity of the length estimates [m/sqrt(s)]: room for what "
                                        "the model leaves out (a lagging actuator)", lo=0.0, hi=1.0)
    hitch_bias_drift: float = param(0.01, "random-walk intensity of the hitch-sensor bias [deg/sqrt(s)]", deg=True,
                                    lo=0.0, hi=10.0)
    initial_hitch_bias_std: float = param(0.5, "prior std of the hitch sensor's bias", deg=True, lo=0.0, hi=10.0)
    max_length_error: float = param(0.5, "each length's estimate stays within this of the believed one [m]",
                                    lo=0.0, hi=5.0)
    max_hitch_bias: float = param(5.0, "the hitch-sensor bias estimate is clamped to +- this", deg=True, lo=0.0,
                                  hi=30.0)


@dataclass(frozen=True, slots=True)
class IpoptConfig:
    """IPOPT's options for the tracker (and the rescue of the Gauss-Newton backends)."""

    tol: float = param(1e-6, "convergence tolerance", lo=0.0, lo_open=True, hi=1.0)
    acceptable_tol: float = param(1e-4, "stop at the first iterate this good (control needs no more)", lo=0.0,
                                  lo_open=True, hi=1.0)
    acceptable_iter: int = param(1, "iterates in a row that must be acceptable", lo=0, hi=1000)
    acceptable_constr_viol_tol: float = param(1e-5, "constraint violation an acceptable iterate may have", lo=0.0,
                                              lo_open=True, hi=1.0)
    acceptable_compl_inf_tol: float = param(1e-4, "complementarity an acceptable iterate may have", lo=0.0,
                                            lo_open=True, hi=1.0)
    mu_init: float = param(1e-3, "initial barrier parameter (small: every solve starts next to the optimum)",
                           lo=0.0, lo_open=True, hi=1.0)
    hessian: str = param("exact", "'exact' Hessian of the Lagrangian or 'gauss-newton' (J_r' J_r plus the "
                                  "clearance rows' curvature)", choices=("exact", "gauss-newton"))


@dataclass(frozen=True, slots=True)
class ReplanConfig:
    """When the closed loop plans again from the measured state (the open-loop replay never does)."""

    enabled: bool = param(True, "replan when the rig has drifted from the plan or the tracker cannot keep clear")
    max_cross_track: float = param(0.5, "replan when the measured trailer is this far from the planned path [m]",
                                   lo=0.01, hi=100.0)
    max_yaw_error: float = param(20.0, "or its heading this far from the path's", deg=True, lo=0.1, hi=180.0)
    max_clearance_slack: float = param(0.15, "or the tracker's prediction misses its clearance margin by this much "
                                             "[m] for `slack_ticks` ticks in a row", lo=0.0, hi=10.0)
    slack_ticks: int = param(5, "ticks in a row the clearance slack must persist", lo=1, hi=10000)
    max_replans: int = param(3, "replans per run at most (the budget)", lo=0, hi=1000)
    min_interval: float = param(2.0, "seconds between two replans at least", lo=0.0, hi=1e4)
    moving_max_wait: float = param(8.0, "or the tracker has waited this long in a row for moving obstacles [s]: the "
                                        "new plan goes around where they stand then", lo=0.0, lo_open=True, hi=1e4)
    max_estimate_shift: float = param(0.1, "or the tracker's geometry estimate puts the trailer of the plan ahead this "
                                           "far from where the plan's lengths put it [m]: the new plan is made for the "
                                           "rig as estimated (0: never)", lo=0.0, hi=10.0)


@dataclass(frozen=True, slots=True)
class CuspConfig:
    """How the tracker's time-indexed reference waits at a change of gear for the rig to get there and stop."""

    tolerance: float = param(0.15, "the rig has reached a cusp when its trailer axle is this close to the planned one "
                                   "[m]", lo=0.0, hi=10.0)
    stop_speed: float = param(0.1, "and its commanded speed is at most this [m/s]", lo=0.0, hi=5.0)
    max_wait: float = param(5.0, "the reference moves on past a cusp the rig has not reached after this long [s]",
                            lo=0.0, hi=600.0)


@dataclass(frozen=True, slots=True)
class ControllerConfig:
    """The NMPC tracker (multiple shooting, IPOPT by default)."""

    horizon: int = param(30, "N, prediction steps", lo=2, hi=200)
    dt: float = param(0.1, "prediction step and control period [s]", lo=0.01, hi=1.0)
    solver: str = param("ipopt", "'ipopt' (IPOPT to convergence), 'sqp' (Gauss-Newton SQP to convergence) or 'rti' "
                                 "(one Gauss-Newton QP per period, the real-time iteration); a failed QP is "
                                 "retried by IPOPT",
                        choices=("ipopt", "sqp", "rti"))
    qp_solver: str = param("qrqp", "the QP solver of 'sqp' and 'rti': 'qrqp' (CasADi's active set; the faster "
                                   "on the shipped scenarios, but measured slow or failing where many clearance rows "
                                   "turn active at once) or 'hpipm' (structure-exploiting interior point)",
                           choices=("qrqp", "hpipm"))
    max_iter: int = param(60, "solver iteration cap per step", lo=1, hi=10000)
    w_trailer_pos: float = param(20.0, "weight on trailer axle position error [1/m^2]", lo=0.0, hi=1e6)
    w_trailer_yaw: float = param(10.0, "weight on trailer yaw error [1/rad^2]", lo=0.0, hi=1e6)
    w_car_pos: float = param(2.0, "weight on car rear-axle position error [1/m^2]", lo=0.0, hi=1e6)
    w_car_yaw: float = param(2.0, "weight on car yaw error [1/rad^2]", lo=0.0, hi=1e6)
    w_speed: float = param(1.0, "weight on speed deviation from the planned speed [s^2/m^2]", lo=0.0, hi=1e6)
    w_steer: float = param(0.5, "weight on steer deviation from the planned steer [1/rad^2]", lo=0.0, hi=1e6)
    w_steer_rate: float = param(0.5, "weight on steering rate [s^2/rad^2]", lo=0.0, hi=1e6)
    w_terminal: float = param(10.0, "terminal cost as a multiple of the stage state weights", lo=0.0, hi=1e6)
    clearance_margin: float = param(0.05, "soft minimum clearance of both bodies' exact footprints [m]",
                                    lo=0.0, hi=2.0)
    w_clearance: float = param(1000.0, "penalty on clearance-slack violation [1/m]", lo=0.0, hi=1e9)
    estimate_bias: bool = param(True, "run the model-error observer: a constant steering bias and the speed scale "
                                      "for offset-free tracking, and (observer.estimate_geometry) the rig's lengths and "
                                      "its hitch sensor's bias")
    substeps: int = param(2, "RK4 steps per period of the prediction model", lo=1, hi=100)
    clearance: bool = param(True, "soft clearance rows of both bodies' exact footprints")
    clearance_sharpness: float = param(200.0, "soft-min sharpness over a body's exact clearance terms [1/m] (reads "
                                              "low by ln(2)/this where two terms tie)", lo=1.0, hi=1e4)
    clearance_tolerance: float = param(0.1, "where the plan has less than margin plus this, the tracker may come up "
                                            "to this much closer than the plan [m]", lo=0.0, hi=2.0)
    clearance_points: int = param(4, "obstacle vertices per body in the exact clearance rows (beside each corner's "
                                     "nearest obstacle)", lo=1, hi=50)
    compiled: bool = param(True, "run the solvers on generated C, compiled once per distinct problem into the "
                                 "user's cache and loaded by every later run and sweep worker (IPOPT about 40 % "
                                 "faster per step; the first compile takes about 35 s at the default horizon; "
                                 "without a C compiler it stays interpreted; false: always interpreted; IPOPT "
                                 "with the gauss-newton Hessian stays interpreted)")
    moving_clearance: float = param(0.5, "distance the rig keeps from moving obstacles [m] (time-varying clearance "
                                         "rows over their predicted poses)", lo=0.0, hi=10.0)
    moving_lookahead: float = param(10.0, "how far ahead [s] the tracker checks its reference against the predicted "
                                          "moving obstacles before it drives on (its horizon at least): far enough "
                                          "to wait where it stands clear rather than in their way", lo=0.0, hi=120.0)
    moving_prediction: str = param("exact", "how the tracker predicts moving obstacles over its horizon: 'exact' "
                                            "(their scenario trajectories) or 'constant_velocity' (from their poses "
                                            "now and one period ago)", choices=("exact", "constant_velocity"))
    max_consecutive_failures: int = param(10, "failed solves in a row after which the tracker commands a stop and "
                                              "the run ends with outcome controller_failure", lo=1, hi=100000)
    observer: ObserverConfig = param(ObserverConfig(), "the model-error observer (with estimate_bias)")
    ipopt: IpoptConfig = param(IpoptConfig(), "IPOPT options")
    replan: ReplanConfig = param(ReplanConfig(), "replanning in the closed loop")
    cusp: CuspConfig = param(CuspConfig(), "waiting at the plan's changes of gear")


@dataclass(frozen=True, slots=True)
class Push:
    """A one-off kick to the true state at a given time."""

    time: float = param(-1.0, "when [s]; negative: no push", lo=-1.0, hi=1e5)
    dx: float = param(0.0, "rig displacement along x [m]", lo=-5.0, hi=5.0)
    dy: float = param(0.0, "rig displacement along y [m]", lo=-5.0, hi=5.0)
    dyaw: float = param(0.0, "trailer yaw kick (the car keeps its yaw, the hitch angle changes)", deg=True,
                        lo=-45.0, hi=45.0)


@dataclass(frozen=True, slots=True)
class ModelError:
    """How the simulated rig differs from the rig the planner and the tracker believe in (fixed, not random).

    Defaults are what a careful user knows of a real rig: the car's wheelbase from its data sheet (1 cm), the
    trailer's wheelbase measured with a tape to a few centimetres, the hitch ball's position behind the rear
    axle to about 5 cm (the axle line is hidden under the car), and a power-steering actuator that follows its
    command with a lag of about 0.1 s.
    """

    wheelbase: float = param(0.01, "true minus believed car wheelbase [m]", lo=-1.0, hi=1.0)
    hitch_offset: float = param(0.05, "true minus believed hitch offset behind the rear axle [m]", lo=-1.0, hi=1.0)
    trailer_wheelbase: float = param(0.03, "true minus believed trailer wheelbase [m]", lo=-1.0, hi=1.0)
    steer_lag: float = param(0.1, "first-order time constant of the steering actuator [s] (0: it follows the "
                                  "commanded ramp exactly)", lo=0.0, hi=5.0)


@dataclass(frozen=True, slots=True)
class DisturbanceConfig:
    """Everything reality does that the plan did not know; each random kind draws from its own seeded stream."""

    steer_bias: float = param(1.5, "constant front-steer bias", deg=True, lo=-20.0, hi=20.0)
    steer_noise: float = param(0.2, "white noise on the delivered steer angle, std", deg=True, lo=0.0, hi=20.0)
    speed_scale_error: float = param(0.05, "delivered speed = commanded * (1 + this)", lo=-0.9, hi=0.9)
    trailer_yaw_rate_noise: float = param(0.3, "lateral-slip disturbance on the trailer yaw rate, std [deg/s]",
                                          deg=True, lo=0.0, hi=90.0)
    process_noise_position: float = param(0.002, "random walk on the rig position, std per tick [m]", lo=0.0,
                                          hi=1.0)
    process_noise_yaw: float = param(0.05, "random walk on both yaw angles, std per tick", deg=True, lo=0.0,
                                     hi=10.0)
    initial_offset: float = param(0.2, "start displaced sideways from the planned start [m]", lo=-5.0, hi=5.0)
    initial_yaw_offset: float = param(3.0, "start rotated from the planned start (both bodies)", deg=True,
                                      lo=-45.0, hi=45.0)
    push: Push = param(Push(), "a one-off push")
    model_error: ModelError = param(ModelError(), "the simulated rig's geometry and steering differ from the model")

    def scaled(self, factor: float) -> "DisturbanceConfig":
        """Every disturbance ``factor`` times as large: biases, noise, offsets, the push and the model error (a
        stress level: 2 is "every default doubled")."""
        return _scaled(self, factor)


@dataclass(frozen=True, slots=True)
class PoseSensor:
    """The car's pose as the rig's localisation gives it every tick (GNSS and odometry fused)."""

    position_noise: float = param(0.01, "noise on the rear axle's position, std [m]", lo=0.0, hi=1.0)
    yaw_noise: float = param(0.2, "noise on the car's yaw, std", deg=True, lo=0.0, hi=10.0)


@dataclass(frozen=True, slots=True)
class HitchSensor:
    """The hitch-angle sensor (an encoder at the ball, or a camera on the drawbar); the trailer's yaw is the car's
    less the hitch angle it reads."""

    noise: float = param(0.2, "noise on the hitch angle, std", deg=True, lo=0.0, hi=10.0)
    bias: float = param(0.3, "constant offset of the reading, measured minus true (a sensor mounted a little off)",
                        deg=True, lo=-10.0, hi=10.0)


@dataclass(frozen=True, slots=True)
class TrailerPoseSensor:
    """A GNSS receiver on the trailer (dual antenna: position and heading), over its axle's centre, as implements
    carry one in agriculture. Absent by default (``rate`` 0)."""

    rate: float = param(0.0, "fixes per second (0: no such sensor); one every round(1 / (rate * dt)) ticks", lo=0.0,
                        hi=100.0)
    position_noise: float = param(0.02, "noise on the trailer axle's position, std [m]", lo=0.0, hi=1.0)
    yaw_noise: float = param(0.5, "noise on the trailer's heading, std", deg=True, lo=0.0, hi=10.0)


@dataclass(frozen=True, slots=True)
class SensorsConfig:
    """What the rig measures and how well: the observer and the tracker see these measurements only."""

    car_pose: PoseSensor = param(PoseSensor(), "the car's pose")
    hitch_angle: HitchSensor = param(HitchSensor(), "the hitch angle")
    trailer_pose: TrailerPoseSensor = param(TrailerPoseSensor(), "a GNSS receiver on the trailer (absent: rate 0)")

    def scaled(self, factor: float) -> "SensorsConfig":
        """Every noise and bias ``factor`` times as large (a stress level)."""
        return _scaled(self, factor)

    @staticmethod
    def exact() -> "SensorsConfig":
        """Sensors without noise or bias: the measurement is the true state."""
        return SensorsConfig(PoseSensor(0.0, 0.0), HitchSensor(0.0, 0.0), TrailerPoseSensor(0.0, 0.0, 0.0))


MOVED_KEYS = {"disturbances.measurement_noise_position": "sensors.car_pose.position_noise",
              "disturbances.measurement_noise_yaw_deg": "sensors.car_pose.yaw_noise_deg (and "
                                                        "sensors.hitch_angle.noise_deg for the trailer)"}
"""Keys that have moved: the reader names the new place."""


@dataclass(frozen=True, slots=True)
class SimConfig:
    """The kinematic plant."""

    substeps: int = param(10, "RK4 sub-steps per control period", lo=1, hi=1000)
    settle_time: float = param(8.0, "time allowed after the plan ends to reach the goal [s]", lo=0.0, hi=600.0)
    time_limit: float = param(300.0, "hard limit on a run's simulated time [s]", lo=1.0, hi=1e5)
    stop_speed: float = param(0.1, "a run ends at the goal once, after the plan's end, the trailer is in the goal "
                                   "region and the commanded speed is at most this [m/s]", lo=0.0, hi=2.0)


@dataclass(frozen=True, slots=True)
class SafetyConfig:
    """The safety layer beside the tracker: it slows or stops the rig before the contact it predicts."""

    enabled: bool = param(True, "supervise the closed loop (the open-loop replay is never supervised: it shows what "
                                "the plan alone does)")
    stop_clearance: float = param(0.03, "slow or stop where the swept bodies (the trailer widened) would come closer "
                                        "than this to the map [m]: the refinement's clearance floor",
                                  lo=0.0, hi=1.0)
    deceleration: float = param(1.5, "the stop's speed ramp [m/s^2]: a firm stop at parking speeds, well inside "
                                     "what a car's brakes give (about 8)", lo=0.05, lo_open=False, hi=20.0)
    reach: float = param(0.05, "the sweep looks this far beyond the stopping distance [m]", lo=0.0, hi=5.0)
    length_uncertainty: float = param(0.1, "how far the true trailer axle may lie from the believed one along the "
                                           "trailer [m]: the hitch offset's and the trailer wheelbase's tape-measure "
                                           "uncertainty (5 cm each); the swept trailer is lengthened by this at both "
                                           "ends and widened by half of it times the sine of the hitch, until an "
                                           "observer gives its own estimate", lo=0.0, hi=2.0)
    noise_sigmas: float = param(2.0, "both bodies are widened by this many standard deviations of the check's pose, "
                                     "as the spread of the measurements it averages shows it (0: not at all)",
                                lo=0.0, hi=10.0)
    filter_ticks: int = param(5, "the check's pose: the mean of the last this many measurements, each carried to "
                                 "now through the commands applied since (1: the measurement alone)", lo=1, hi=50)
    max_replans: int = param(3, "replans after stops per run at most; a stop beyond them ends the run "
                                "stopped_safe", lo=0, hi=100)
    replan_forward: bool = param(True, "a replan after a stop may pull forward (both gears) even where the planner "
                                       "is reverse-only, as a driver pulls forward and tries again; false: the "
                                       "planner as configured")


def _scaled(obj, factor: float):
    """A config dataclass with every float field times ``factor`` (nested ones too); a push's time stays."""
    changes = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if dataclasses.is_dataclass(v):
            changes[f.name] = _scaled(v, factor)
        elif isinstance(v, float) and not (isinstance(obj, Push) and f.name == "time"):
            changes[f.name] = v * factor
    return dataclasses.replace(obj, **changes)
