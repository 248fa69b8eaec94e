"""``recording.rrd``: every run as a Rerun recording, written while it runs and laid out by an embedded blueprint.

Entity tree::

    /world                                   static Transform3D(scale=[1, -1, 1]): the 2-D view is y-down,
                                             so everything below is drawn mirrored and the scene reads y-up
    /world/map                               static Transform3D scaling image pixels to metres
    /world/map/occupied, /world/map/inflated static RGBA images of the binary and the inflated grid
    /world/bounds, /world/obstacles          static outlines
    /world/moving/<name>                     a moving obstacle's outline, a row every control period on
                                             ``sim_time`` over its trajectory (it holds its last pose after)
    /world/explored/free, .../rejected       static, the planner's primitives (trailer axle), one batch each
    /world/plan/car, /world/plan/trailer     static, planned rear-axle and trailer-axle paths
    /world/goal                              static goal point and heading arrow
    /world/<run>/car, .../trailer            one row per tick: closed body outlines
    /world/<run>/hitch                       one row per tick: hitch point
    /world/<run>/trace                       one row per tick: the last driven segment of the trailer axle; the
                                             blueprint shows this entity's whole history up to the cursor, so the
                                             trace costs O(1) per tick instead of re-logging the growing polyline
    /world/<run>/horizon, .../reference_window   one row per tick (once the controller has one): NMPC prediction
                                             and the reference window it tracked, as trailer-axle paths
    /world/<run>/replan                      one row per replan, at the tick that adopted it: the new plan's
                                             trailer-axle path (the latest row up to the cursor is the plan in use)
    /world/<run>/safety_stop                 one row per safety stop, at the tick it began: a marker at the trailer
                                             axle labelled with its reason
    /safety/<run>                            a text log, one warning line per safety stop
    /plots/<panel>/<run>/<signal>            scalar series on ``sim_time``, sent in bulk with ``send_columns``
    /plots/<panel>/plan/<signal>             the plan's series on the same time axis
    /plots/tracking/<run>/replan             a marker per replan at its tick (value: the cross-track error then)
    /scenario, /metrics                      text documents (resolved scenario YAML, metrics JSON)

Runs share the ``sim_time`` timeline (seconds from the start of each run), so scrubbing shows the open-loop replay
and the closed-loop tracker side by side at the same time into the manoeuvre. Colours, radii and series names are
static components logged once per entity; the per-tick rows carry geometry only.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path
from typing import Callable, NamedTuple

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stack.core.angles import wrap_angle
from stack.core.footprint import car_polygon, trailer_polygon
from stack.core.kinematics import hitch_point, trailer_axle
from stack.core.records import GEOMETRY_COLUMNS, RunContext, RunResult, StepRecord
from stack.sinks.files import json_ready
from stack.sinks.live_base import one_line

APPLICATION_ID = "trailer-stack"
TIMELINE = "sim_time"
MOVING_STEP_S = 0.1
"""How often a moving obstacle's outline is logged [s] (the default control period)."""
MOVING_COLOUR = (215, 25, 25)
DEFAULT_RUNS = ("open_loop", "closed_loop")

# (panel entity, panel title) in the order they stack in the blueprint.
PANELS = (("tracking", "tracking errors"), ("steer_speed", "steering & speed"), ("hitch", "hitch angle"),
          ("solve_time", "solve time"), ("geometry", "geometry estimate (minus believed)"))
GEOMETRY_SIGNALS = (("axle_distance_cm", "L_H + L_T [cm]"), ("axle_distance_low_cm", "L_H + L_T - sigma [cm]"),
                    ("axle_distance_high_cm", "L_H + L_T + sigma [cm]"), ("hitch_offset_cm", "L_H [cm]"),
                    ("trailer_wheelbase_cm", "L_T [cm]"), ("hitch_bias_deg", "hitch sensor bias [deg]"))
"""The observer's estimate as plotted, each against the believed rig (the bias against none)."""

# (panel, signal, legend suffix): the scalar series of each run, computed by :func:`series_columns`.
SIGNALS = (("tracking", "e_ct", "cross-track [m]"), ("tracking", "e_yaw_deg", "yaw error [deg]"),
           ("steer_speed", "steer_deg", "steer applied [deg]"), ("steer_speed", "speed", "speed applied [m/s]"),
           ("hitch", "hitch_deg", "hitch [deg]"), ("solve_time", "solve_ms", "solve [ms]"))
PLAN_SIGNALS = (("steer_speed", "steer_deg", "plan steer [deg]"), ("steer_speed", "speed", "plan speed [m/s]"),
                ("hitch", "hitch_deg", "plan hitch [deg]"))

RUN_COLOURS = (("open_loop", (235, 120, 30)), ("closed_loop", (40, 110, 235)))
OTHER_RUN_COLOUR = (150, 60, 200)
PLAN_COLOUR = (40, 40, 40)
TRAILER_PATH_COLOUR = (30, 150, 70)
REPLAN_COLOUR = (240, 190, 25)
STOP_COLOUR = (220, 30, 30)
GOAL_COLOUR = (220, 0, 200)


def recording_id(scenario_name: str, seed: int, started: _dt.datetime) -> str:
    """A readable recording id from scenario, seed and start time (the caller passes the time in)."""
    return f"{scenario_name}-seed{seed}-{started.strftime('%Y%m%dT%H%M%S')}"


def run_colour(run: str) -> tuple[int, int, int]:
    """The colour of a run in both the scene and the plots."""
    return next((c for r, c in RUN_COLOURS if r == run), OTHER_RUN_COLOUR)


def _tint(colour: tuple[int, int, int], amount: float) -> tuple[int, int, int]:
    """Mix a colour towards white, to tell two signals of one run apart in one panel."""
    return tuple(int(round(c + (255 - c) * amount)) for c in colour)


def _closed(poly: np.ndarray) -> np.ndarray:
    """A polygon ``[n, 2]`` as a closed strip ``[n + 1, 2]`` (LineStrips2D does not close loops itself)."""
    return np.vstack((poly, poly[:1]))


def series_columns(x: np.ndarray, u_applied: np.ndarray, e_ct: np.ndarray, e_yaw: np.ndarray,
                   solve_ms: np.ndarray) -> dict[str, np.ndarray]:
    """The plotted signals of :data:`SIGNALS` from struct-of-arrays inputs, angles in degrees."""
    x, u = np.asarray(x, dtype=float).reshape(-1, 4), np.asarray(u_applied, dtype=float).reshape(-1, 2)
    return {"e_ct": np.asarray(e_ct, dtype=float), "e_yaw_deg": np.degrees(np.asarray(e_yaw, dtype=float)),
            "steer_deg": np.degrees(u[:, 1]), "speed": u[:, 0],
            "hitch_deg": np.degrees(wrap_angle(x[:, 2] - x[:, 3])), "solve_ms": np.asarray(solve_ms, dtype=float)}


def default_blueprint(runs: tuple[str, ...] = DEFAULT_RUNS) -> rrb.Blueprint:
    """The layout a recording opens with: the top-down scene above, the four time-series panels below it."""
    # The view's origin is "/" so that the flip logged at /world applies to everything it shows.
    trace_history = rrb.VisibleTimeRanges(timeline=TIMELINE, start=rrb.TimeRangeBoundary.infinite(),
                                          end=rrb.TimeRangeBoundary.cursor_relative(seconds=0.0))
    scene = rrb.Spatial2DView(origin="/", contents="/world/**", name="top-down (y up)",
                              overrides={f"/world/{r}/trace": trace_history for r in runs})
    plots = rrb.Grid(*(rrb.TimeSeriesView(origin=f"/plots/{panel}", name=title,
                                          plot_legend=rrb.PlotLegend(corner="RightTop", visible=True))
                       for panel, title in PANELS), grid_columns=2)
    # Parking scenes are wide and shallow: the scene gets the full width, the panels a 2 x 2 grid below it.
    # "following" opens a finished file at its last tick, with the whole driven trace in view.
    return rrb.Blueprint(rrb.Vertical(scene, plots, row_shares=[3, 2]),
                         rrb.TimePanel(timeline=TIMELINE, state="collapsed", play_state="following"),
                         rrb.BlueprintPanel(state="collapsed"), rrb.SelectionPanel(state="collapsed"),
                         auto_views=False)


def _grid_rgba(mask: np.ndarray, colour: tuple[int, int, int, int]) -> np.ndarray:
    """An ``[ny, nx, 4]`` image: ``colour`` where ``mask``, transparent elsewhere.

    Row 0 is the grid's lowest row (y_min); the /world flip puts it at the bottom of the view.
    """
    img = np.zeros(mask.shape + (4,), dtype=np.uint8)
    img[mask] = colour
    return img


class _Tick(NamedTuple):
    """What the sink keeps of one StepRecord until it is sent."""

    t: float
    x: np.ndarray
    u_applied: np.ndarray
    e_ct: float
    e_yaw: float
    solve_ms: float
    predicted: np.ndarray | None
    reference: np.ndarray | None


class RerunSink:
    """Writes ``recording.rrd`` incrementally; a :class:`stack.core.records.Sink`.

    The file, with its blueprint, exists from construction; with ``live_urls`` the same recording also streams to
    those Rerun gRPC servers (the live viewers of :mod:`stack.sinks.live`), and a viewer lost on the way is one
    line through ``notice`` when the sink closes. Every tick becomes one row of each per-tick entity
    on ``sim_time``; rows are sent ``batch_ticks`` at a time with ``send_columns``, because building one Rerun
    archetype costs far more than the numpy that fills a whole batch (a few hundred microseconds each here,
    against a tick budget of a few milliseconds). The scalar series go out in bulk when a run ends, from the
    RunResult arrays (on ``close`` from the kept ticks, for a run cut short without ``end_run``). ``close``
    sends what is left, then flushes and writes the footer.
    """

    def __init__(self, path: Path, recording_id: str, runs: tuple[str, ...] = DEFAULT_RUNS,
                 batch_ticks: int = 20, flush_timeout_s: float = 30.0, live_urls: tuple[str, ...] = (),
                 notice: Callable[[str], None] = lambda s: None):
        if batch_ticks < 1:
            raise ValueError("batch_ticks must be at least 1")
        self._rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
        # Wall-clock log times would make two recordings of the same run differ for no reason.
        self._rec.set_log_time_enabled(False)
        blueprint = default_blueprint(tuple(runs))
        if live_urls:
            # One recording into the file and every live viewer: the same rows, the same blueprint.
            self._rec.set_sinks(rr.FileSink(Path(path)), *(rr.GrpcSink(u) for u in live_urls),
                                default_blueprint=blueprint)
        else:
            self._rec.save(Path(path), default_blueprint=blueprint)
        self._live_urls = tuple(live_urls)
        self._notice = notice
        self._batch_ticks = batch_ticks
        self._flush_timeout_s = flush_timeout_s
        self._vehicle = None
        self._ticks: dict[str, list[_Tick]] = {}
        """Per run, every tick so far (kept for the scalar series of a run that never ends)."""
        self._sent: dict[str, int] = {}
        """Per run, how many of its ticks have had their geometry sent."""
        self._last_trailer: dict[str, np.ndarray] = {}
        self._has_horizon: set[str] = set()
        self._replanned: set[str] = set()
        """Runs whose replan entities are styled."""
        self._believed = None
        self._closed = False

    # -- Sink protocol -------------------------------------------------------------------------------------

    def begin(self, context: RunContext) -> None:
        """Log the static scene: map, obstacles, explored tree, plan, goal and the plan's series."""
        rec, p = self._rec, context.vehicle
        self._vehicle = context.rig  # the runs are drawn as the simulated rig; the plans as the believed one
        self._believed = p
        rec.send_recording_name(f"{context.scenario_name} (seed {context.seed})")
        rec.log("/scenario", rr.TextDocument(context.resolved_yaml, media_type=rr.MediaType.TEXT), static=True)
        rec.log("/world", rr.Transform3D(scale=[1.0, -1.0, 1.0]), static=True)
        self._log_map(context)
        self._log_moving(context.world.moving)
        self._log_explored(context.explored)
        if context.plan is not None:
            self._log_plan(context.plan, p)
        g = context.goal
        rec.log("/world/goal", rr.Points2D([[g.x, g.y]], radii=0.15, colors=[GOAL_COLOUR], labels=["goal"],
                                           show_labels=True, draw_order=30.0), static=True)
        rec.log("/world/goal/heading", rr.Arrows2D(origins=[[g.x, g.y]],
                                                   vectors=[[1.5 * math.cos(g.yaw), 1.5 * math.sin(g.yaw)]],
                                                   radii=0.05, colors=[GOAL_COLOUR], draw_order=30.0), static=True)

    def step(self, record: StepRecord) -> None:
        """Keep one tick; send the run's pending rows once a batch is full. A replan goes out at once."""
        run, d = record.run, record.diagnostics
        ticks = self._ticks.get(run)
        if ticks is None:
            self._style_run(run)
            ticks = self._ticks[run] = []
            self._sent[run] = 0
        ticks.append(_Tick(float(record.t), np.array(record.x, dtype=float), np.array(record.u_applied, dtype=float),
                           float(record.e_ct), float(record.e_yaw), float(d.solve_ms),
                           None if d.predicted is None else np.array(d.predicted, dtype=float),
                           None if d.reference is None else np.array(d.reference, dtype=float)))
        if record.replan is not None:
            self._log_replan(run, float(record.t), record.replan, float(record.e_ct))
        if record.stop is not None:
            self._log_stop(run, record.stop, np.asarray(record.x, dtype=float))
        if len(ticks) - self._sent[run] >= self._batch_ticks:
            self._send_geometry(run)

    def end_run(self, result: RunResult, metrics: dict) -> None:
        """Send the run's last rows, its scalar series in bulk from the result arrays, and its metrics as text."""
        run = result.run
        if run in self._ticks:
            self._send_geometry(run)
        else:
            self._style_run(run)
        self._ticks[run] = []
        self._sent[run] = 0
        self._send_series(run, result.t, series_columns(result.x, result.u_applied, result.e_ct, result.e_yaw,
                                                        result.solve_ms))
        self._send_estimate(run, result.t, result.geometry)
        self._rec.log(f"/metrics/{run}", rr.TextDocument(
            json.dumps(json_ready({"outcome": result.outcome, **metrics}), indent=2), media_type=rr.MediaType.TEXT),
            static=True)

    def close(self, metrics: dict) -> None:
        """Send what runs that never ended kept, the final metrics, then flush and write the footer.

        Safe to call twice; the footer is written even when sending the leftovers fails.
        """
        if self._closed:
            return
        self._closed = True
        try:
            for run, ticks in self._ticks.items():
                if ticks:
                    self._send_geometry(run)
                    self._send_series(run, np.array([k.t for k in ticks]), series_columns(
                        np.array([k.x for k in ticks]), np.array([k.u_applied for k in ticks]),
                        np.array([k.e_ct for k in ticks]), np.array([k.e_yaw for k in ticks]),
                        np.array([k.solve_ms for k in ticks])))
            self._ticks.clear()
            self._rec.log("/metrics", rr.TextDocument(json.dumps(json_ready(metrics), indent=2),
                                                      media_type=rr.MediaType.TEXT), static=True)
        finally:
            try:
                self._flush()
            finally:
                # The footer (the file's index) is written when the file sink disconnects.
                self._rec.disconnect()

    # -- helpers -------------------------------------------------------------------------------------------

    def _flush(self) -> None:
        """Flush every sink; a live viewer that went away is a notice, not a failure (the file sink flushes anyway)."""
        try:
            self._rec.flush(timeout_sec=self._flush_timeout_s)
        except RuntimeError as e:
            if not (self._live_urls and "grpc" in str(e).lower()):
                raise
            self._notice(f"Rerun live viewer: lost during the run ({one_line(e)}); recording.rrd is written in full")

    def _log_map(self, context: RunContext) -> None:
        rec, grid, inflated, world = self._rec, context.grid, context.inflated, context.world
        res = grid.resolution
        rec.log("/world/map", rr.Transform3D(translation=[grid.origin[0], grid.origin[1], 0.0],
                                             scale=[res, res, 1.0]), static=True)
        occ = np.asarray(grid.occupied, dtype=bool)
        ring = np.asarray(inflated.occupied, dtype=bool) & ~occ
        rec.log("/world/map/inflated", rr.Image(_grid_rgba(ring, (250, 190, 110, 150)), color_model="RGBA",
                                                draw_order=-20.0), static=True)
        rec.log("/world/map/occupied", rr.Image(_grid_rgba(occ, (70, 70, 70, 255)), color_model="RGBA",
                                                draw_order=-10.0), static=True)
        x0, y0, x1, y1 = world.bounds
        rec.log("/world/bounds", rr.LineStrips2D([[[x0, y0], [x1, y0], [x1, y1], [x0, y1], [x0, y0]]],
                                                 radii=0.04, colors=[(120, 120, 120)], draw_order=0.0),
                static=True)
        if world.obstacles:
            rec.log("/world/obstacles", rr.LineStrips2D([_closed(o) for o in world.obstacles], radii=0.05,
                                                        colors=[(0, 0, 0)], draw_order=1.0), static=True)

    def _log_moving(self, moving) -> None:
        """Each moving obstacle's outline on ``sim_time``, sampled every :data:`MOVING_STEP_S` from 0 to the end of
        its trajectory (the trajectory's own times included): the viewer holds the last row after it."""
        for i, o in enumerate(moving):
            path = f"/world/moving/{rr.escape_entity_path_part(o.name)}"
            end = max(float(o.t[-1]), 0.0)
            times = np.union1d(np.arange(0.0, end + MOVING_STEP_S, MOVING_STEP_S), o.t[o.t >= 0.0])
            polys = o.polygon_at(times)
            self._rec.log(path, rr.LineStrips2D.from_fields(radii=[0.06], colors=[MOVING_COLOUR], labels=[o.name],
                                                            show_labels=True, draw_order=22.0), static=True)
            self._rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                                   columns=rr.LineStrips2D.columns(strips=np.concatenate((polys, polys[:, :1]),
                                                                                         axis=1)))

    def _log_explored(self, tree) -> None:
        collided = np.asarray(tree.collided, dtype=bool)
        xy = np.asarray(tree.trailer_xy, dtype=float)
        for name, mask, colour in (("free", ~collided, (60, 120, 220, 110)), ("rejected", collided,
                                                                               (220, 60, 60, 90))):
            if mask.any():
                self._rec.log(f"/world/explored/{name}", rr.LineStrips2D(xy[mask], radii=0.015, colors=[colour],
                                                                         draw_order=-5.0), static=True)

    def _log_plan(self, plan, p) -> None:
        rec = self._rec
        rec.log("/world/plan/car", rr.LineStrips2D([plan.x[:, :2]], radii=0.035, colors=[(200, 150, 60)],
                                                   draw_order=5.0), static=True)
        rec.log("/world/plan/trailer", rr.LineStrips2D([trailer_axle(plan.x, p)], radii=0.035,
                                                       colors=[TRAILER_PATH_COLOUR], draw_order=5.0), static=True)
        rec.log("/world/plan/status", rr.TextDocument(f"plan: {plan.refinement_status}"), static=True)
        if plan.search is not None:  # the Hybrid A* path the plan was refined from, thin and grey
            rec.log("/world/plan/search_trailer", rr.LineStrips2D([trailer_axle(plan.search.x, p)], radii=0.015,
                                                                  colors=[(150, 150, 150)], draw_order=4.0),
                    static=True)
        values = {"steer_deg": np.degrees(plan.u[:, 1]), "speed": plan.u[:, 0],
                  "hitch_deg": np.degrees(wrap_angle(plan.x[:, 2] - plan.x[:, 3]))}
        for i, (panel, signal, legend) in enumerate(PLAN_SIGNALS):
            path = f"/plots/{panel}/plan/{signal}"
            rec.log(path, rr.SeriesLines(names=[legend], colors=[_tint(PLAN_COLOUR, 0.4 * (i % 2))], widths=[1.5]),
                    static=True)
            rec.send_columns(path, indexes=[rr.TimeColumn(TIMELINE, duration=plan.t)],
                             columns=rr.Scalars.columns(scalars=values[signal]))

    def _log_replan(self, run: str, t: float, plan, e_ct: float) -> None:
        """The plan ``run`` adopted at ``t``: its trailer path in the scene and a marker in the tracking panel."""
        rec, line, marker = self._rec, f"/world/{run}/replan", f"/plots/tracking/{run}/replan"
        if run not in self._replanned:
            self._replanned.add(run)
            rec.log(line, rr.LineStrips2D.from_fields(radii=[0.05], colors=[REPLAN_COLOUR], draw_order=12.0),
                    static=True)
            rec.log(marker, rr.SeriesPoints(names=[f"{run} replan"], colors=[REPLAN_COLOUR], markers=["diamond"],
                                            marker_sizes=[6.0]), static=True)
        index = [rr.TimeColumn(TIMELINE, duration=[t])]
        path = trailer_axle(np.asarray(plan.x, dtype=float), self._believed)
        rec.send_columns(line, indexes=index, columns=rr.LineStrips2D.columns(strips=[path]))
        rec.send_columns(marker, indexes=index, columns=rr.Scalars.columns(scalars=[e_ct]))

    def _log_stop(self, run: str, stop, x: np.ndarray) -> None:
        """A safety stop of ``run``, at its tick: a marker where the trailer axle was, labelled with its reason, and a
        warning line in the run's safety log."""
        rec, index = self._rec, [rr.TimeColumn(TIMELINE, duration=[float(stop.t)])]
        where = trailer_axle(x, self._vehicle)
        rec.send_columns(f"/world/{run}/safety_stop", indexes=index, columns=rr.Points2D.columns(
            positions=[where], radii=[0.2], colors=[STOP_COLOUR], labels=[f"stop: {stop.reason}"]))
        rec.send_columns(f"/safety/{run}", indexes=index, columns=rr.TextLog.columns(
            text=[f"safety stop at {stop.t:.1f} s: {stop.reason}"], level=["WARN"]))

    def _style_run(self, run: str) -> None:
        """Colours, widths and names of a run's entities, logged once as static components.

        Static components apply to every row of the entity, so the per-tick rows carry positions only.
        """
        rec, colour = self._rec, run_colour(run)
        base = f"/world/{run}"
        rec.log(f"{base}/car", rr.LineStrips2D.from_fields(radii=[0.04], colors=[colour], draw_order=20.0),
                static=True)
        rec.log(f"{base}/trailer", rr.LineStrips2D.from_fields(radii=[0.04], colors=[_tint(colour, 0.35)],
                                                               draw_order=20.0), static=True)
        rec.log(f"{base}/hitch", rr.Points2D.from_fields(radii=[0.1], colors=[colour], draw_order=21.0), static=True)
        rec.log(f"{base}/trace", rr.LineStrips2D.from_fields(radii=[0.05], colors=[colour], draw_order=15.0),
                static=True)
        rec.log(f"{base}/horizon", rr.LineStrips2D.from_fields(radii=[0.06], colors=[(230, 30, 30)],
                                                               draw_order=25.0), static=True)
        rec.log(f"{base}/reference_window", rr.LineStrips2D.from_fields(radii=[0.06], colors=[(20, 180, 180)],
                                                                        draw_order=24.0), static=True)
        for panel, signal, legend in SIGNALS:
            # The second signal of a panel is drawn lighter so the two read apart in one legend.
            nth = [s for pn, s, _ in SIGNALS if pn == panel].index(signal)
            rec.log(f"/plots/{panel}/{run}/{signal}",
                    rr.SeriesLines(names=[f"{run} {legend}"], colors=[_tint(colour, 0.5 * nth)], widths=[1.5]),
                    static=True)

    def _send_geometry(self, run: str) -> None:
        """One row per pending tick of ``run`` for each per-tick entity, one ``send_columns`` per entity."""
        ticks = self._ticks[run][self._sent[run]:]
        if not ticks:
            return
        self._sent[run] += len(ticks)
        rec, p, base = self._rec, self._vehicle, f"/world/{run}"
        x = np.array([k.x for k in ticks])
        index = [rr.TimeColumn(TIMELINE, duration=np.array([k.t for k in ticks]))]
        car, trailer = car_polygon(x, p), trailer_polygon(x, p)
        rec.send_columns(f"{base}/car", indexes=index,
                         columns=rr.LineStrips2D.columns(strips=np.concatenate((car, car[:, :1]), axis=1)))
        rec.send_columns(f"{base}/trailer", indexes=index,
                         columns=rr.LineStrips2D.columns(strips=np.concatenate((trailer, trailer[:, :1]), axis=1)))
        rec.send_columns(f"{base}/hitch", indexes=index, columns=rr.Points2D.columns(positions=hitch_point(x, p)))
        tr = trailer_axle(x, p)
        prev = np.vstack((self._last_trailer.get(run, tr[0])[None], tr[:-1]))
        self._last_trailer[run] = tr[-1]
        rec.send_columns(f"{base}/trace", indexes=index, columns=rr.LineStrips2D.columns(
            strips=np.stack((prev, tr), axis=1)))
        if run in self._has_horizon or any(k.predicted is not None for k in ticks):
            self._has_horizon.add(run)
            for entity, states in (("horizon", [k.predicted for k in ticks]),
                                   ("reference_window", [k.reference for k in ticks])):
                # A tick without one gets an empty row, so a stale horizon does not linger on screen.
                strips = [trailer_axle(s, p) for s in states if s is not None]
                lengths = [0 if s is None else 1 for s in states]
                cols = rr.LineStrips2D.columns(strips=strips if strips else np.zeros((0, 2, 2)))
                rec.send_columns(f"{base}/{entity}", indexes=index, columns=cols.partition(lengths=lengths))

    def _send_estimate(self, run: str, t: np.ndarray, geometry: np.ndarray) -> None:
        """The observer's estimate of ``run`` per tick (``geometry[N, 7]``, :data:`GEOMETRY_COLUMNS`), where it has one:
        the lengths against the believed ones, the axle distance within one sigma, and the hitch sensor's bias."""
        ok = np.isfinite(geometry).all(axis=1) if geometry.size else np.zeros(0, dtype=bool)
        if not ok.any():
            return
        g, b = dict(zip(GEOMETRY_COLUMNS, np.asarray(geometry, dtype=float)[ok].T)), self._believed
        axle = 100.0 * (g["hitch_offset"] + g["trailer_wheelbase"] - b.hitch_offset - b.trailer_wheelbase)
        values = {"axle_distance_cm": axle, "axle_distance_low_cm": axle - 100.0 * g["axle_std"],
                  "axle_distance_high_cm": axle + 100.0 * g["axle_std"],
                  "hitch_offset_cm": 100.0 * (g["hitch_offset"] - b.hitch_offset),
                  "trailer_wheelbase_cm": 100.0 * (g["trailer_wheelbase"] - b.trailer_wheelbase),
                  "hitch_bias_deg": np.degrees(g["hitch_bias"])}
        index = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float)[ok])]
        colour = dict(RUN_COLOURS).get(run, OTHER_RUN_COLOUR)
        for i, (signal, legend) in enumerate(GEOMETRY_SIGNALS):
            path = f"/plots/geometry/{run}/{signal}"
            self._rec.log(path, rr.SeriesLines(names=[f"{run} {legend}"], colors=[_tint(colour, 0.15 * i)],
                                               widths=[2.0 if i == 0 else 1.0]), static=True)
            self._rec.send_columns(path, indexes=index, columns=rr.Scalars.columns(scalars=values[signal]))

    def _send_series(self, run: str, t: np.ndarray, columns: dict[str, np.ndarray]) -> None:
        if len(t) == 0:
            return
        index = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]
        for panel, signal, _ in SIGNALS:
            self._rec.send_columns(f"/plots/{panel}/{run}/{signal}", indexes=index,
                                   columns=rr.Scalars.columns(scalars=columns[signal]))
