"""``recording.mcap``: every run as an MCAP log that opens in Foxglove without set-up, written while it runs.

Encoding: JSON messages with JSON Schemas, not protobuf. The Foxglove well-known schemas ship as JSON Schemas
(copied into ``foxglove_schemas/`` from ``@foxglove/schemas``), so embedding them needs no generated code, no
protobuf runtime and no extra Python dependency; a message is readable with ``json.loads`` and a text editor,
which is what regression reviews and ``stack-metrics`` want. The costs are size (zstd chunk compression takes
most of it back) and the rules Foxglove's JSON decoding imposes: every field of a schema present, enums as
integers, ``bytes`` fields as base64 strings (the occupancy grids). Floats go out with Python's ``repr``, which
round-trips exactly, so values read back equal the in-memory records bit for bit; non-finite floats, which JSON
cannot hold, are written as ``null``. The Foxglove SDK (``foxglove-sdk``, which serves the live WebSocket, see
``foxglove_server.py``) ships these schemas as protobuf descriptors only and encodes its typed messages as
protobuf; taking them from it would turn every ``foxglove.*`` channel here into protobuf, so the copies stay, and
the live server advertises the same JSON Schemas this file embeds.

Topics (``<run>`` is ``open_loop`` or ``closed_loop``; log and publish times are simulation time, static
content at 0, so two recordings of the same run are identical)::

    /map/occupancy, /map/inflated     foxglove.Grid, one message each (uint8 0 free / 100 occupied)
    /map/scene                        foxglove.SceneUpdate: map bounds, obstacles, goal
    /plan/scene                       foxglove.SceneUpdate: planned car and trailer paths
    /plan/explored                    foxglove.SceneUpdate: the explored primitive tree
    /plan/states                      trailer_stack.Plan: the plan's arrays
    /<run>/replan                     trailer_stack.Plan at each tick that adopted a new plan: its arrays, times on
                                      the run's clock (from the adoption tick's time); drawn in /<run>/scene as
                                      the entity <run>/replan (its trailer path), which the next replan replaces
    /<run>/scene                      foxglove.SceneUpdate per tick: bodies, hitch, trace segment, NMPC horizon,
                                      the moving obstacles' outlines (entities <run>/moving/<name>)
    /<run>/tf/car, /<run>/tf/trailer  foxglove.FrameTransform per tick: map -> <run>/car, map -> <run>/trailer
    /<run>/state                      trailer_stack.State per tick: true and measured state, hitch, trailer axle
    /<run>/input                      trailer_stack.Input per tick: commanded and applied (v_r, delta_f)
    /<run>/reference                  trailer_stack.Reference per tick: the time-indexed reference state
    /<run>/errors                     trailer_stack.Errors per tick: e_ct, e_yaw, clearance
    /<run>/solver                     trailer_stack.Solver per tick: solve time, iterations, status, failure,
                                      bias estimate, predicted horizon and reference window
    /<run>/safety                     trailer_stack.SafetyStop at each tick the safety layer began a stop: its
                                      swept clearance, its reason and where the trailer was
    /<run>/geometry                   trailer_stack.Geometry per tick with an observer: the estimated lengths and
                                      hitch-sensor bias, each with its standard deviation

Metadata records: ``scenario`` (name, seed, runs, resolved YAML), ``goal`` and ``vehicle`` (JSON of the
dataclasses, so the log alone suffices to recompute goal errors), ``run/<run>`` when a run ends (outcome, ticks,
why a stopped_safe run could not go on, the loop's metrics for it) and ``metrics`` on close (the final metrics.json content).
"""

from __future__ import annotations

import base64
import dataclasses
import json
import math
from importlib import resources
from pathlib import Path
from typing import Protocol

import mcap
import numpy as np
from mcap.writer import CompressionType, Writer

from stack.core.angles import wrap_angle
from stack.core.footprint import car_polygon, trailer_polygon
from stack.core.kinematics import hitch_point, trailer_axle
from stack.core.records import GEOMETRY_COLUMNS, RunContext, RunResult, StepRecord
from stack.sinks.files import json_ready

SCHEMA_PREFIX = "trailer_stack."
MAP_FRAME = "map"

# Custom message layouts: (name, description, ((field, kind), ...)), kinds resolved by _json_type.
_TICK = (("k", "int"), ("t", "num"))
CUSTOM_SCHEMAS = (
    ("State", "True state (x_r, y_r, psi1, psi2) at the start of a tick, what the controller measured, the hitch "
              "angle psi1 - psi2 wrapped to [-pi, pi) and the trailer axle position. SI units, radians.",
     _TICK + (("x_r", "num"), ("y_r", "num"), ("psi1", "num"), ("psi2", "num"), ("hitch", "num"),
              ("trailer_x", "num"), ("trailer_y", "num"), ("measured", "state4"))),
    ("Input", "The controller's command and what the actuators delivered: rear-axle speed [m/s], front steer [rad].",
     _TICK + (("command", "input2"), ("applied", "input2"))),
    ("Reference", "The time-indexed reference state at the tick and its trailer axle position.",
     _TICK + (("x_r", "num"), ("y_r", "num"), ("psi1", "num"), ("psi2", "num"), ("trailer_x", "num"),
              ("trailer_y", "num"))),
    ("Errors", "Signed trailer cross-track error [m], trailer yaw error [rad], exact footprint clearance [m], exact "
               "distance to the nearest moving obstacle [m] (null without any), the least clearance the safety "
               "layer's sweep found [m] (null where it did not check).",
     _TICK + (("e_ct", "num"), ("e_yaw", "num"), ("clearance", "num"), ("moving_clearance", "num"),
              ("safety_clearance", "num"))),
    ("Solver", "Controller diagnostics; predicted and reference are [N + 1][4] state rows, empty without a horizon; "
               "yielding: the reference waited for a moving obstacle.",
     _TICK + (("solve_ms", "num"), ("iterations", "int"), ("status", "str"), ("failed", "bool"),
              ("bias_estimate", "num"), ("predicted", "rows"), ("reference", "rows"), ("yielding", "bool"))),
    ("Geometry", "The observer's estimate at the tick: the hitch offset and the trailer wheelbase [m], the hitch sensor's "
                 "bias (measured minus true) [rad], each one's standard deviation, and that of the straight rig's "
                 "axle distance L_H + L_T [m]. Only ticks with an estimate.",
     _TICK + tuple((c, "num") for c in GEOMETRY_COLUMNS)),
    ("SafetyStop", "A stop the safety layer began at this tick: the least clearance its sweep of the believed "
                   "bodies found [m], how far ahead along the car's rear-axle travel [m], why in words, and where "
                   "the trailer axle was.",
     _TICK + (("clearance", "num"), ("travel", "num"), ("reason", "str"), ("trailer_x", "num"),
              ("trailer_y", "num"))),
    ("Plan", "The planned path: times [s], states [N][4], inputs [N][2], gear (-1 reverse, +1 forward, 0 rest), "
             "the steering actuator's angle [N] [rad] (empty when the plan has none: a search path), and status: "
             "'refined', or that it is the search path and why. A replan's times are on the run's clock, starting "
             "at the tick that adopted it.",
     (("t", "nums"), ("x", "rows"), ("u", "rows"), ("gear", "ints"), ("steer", "nums"), ("status", "str"))),
)
PER_TICK_CUSTOM = ("state", "input", "reference", "errors", "solver")
"""Custom topics written once per tick of each run, ``/<run>/<name>`` with schema ``trailer_stack.<Name>``."""

REPLAN_COLOUR = (0.95, 0.75, 0.1)
MOVING_COLOUR = (0.85, 0.1, 0.1)
RUN_COLOURS = (("open_loop", (0.92, 0.47, 0.12)), ("closed_loop", (0.16, 0.43, 0.92)))
OTHER_RUN_COLOUR = (0.6, 0.25, 0.8)
LINE_STRIP, LINE_LOOP, LINE_LIST = 0, 1, 2
UINT8 = 1


def _object(fields) -> dict:
    """A JSON Schema object with every field required, as Foxglove's JSON decoding expects."""
    return {"type": "object", "properties": {k: _json_type(kind) for k, kind in fields},
            "required": [k for k, _ in fields]}


def _json_type(kind: str) -> dict:
    """The JSON Schema of a field kind; "num" may be null, which is how non-finite floats are written."""
    if kind == "num":
        return {"type": ["number", "null"]}
    if kind in ("int", "bool"):
        return {"type": "integer" if kind == "int" else "boolean"}
    if kind == "str":
        return {"type": "string"}
    if kind == "nums":
        return {"type": "array", "items": _json_type("num")}
    if kind == "ints":
        return {"type": "array", "items": _json_type("int")}
    if kind == "rows":
        return {"type": "array", "items": _json_type("nums")}
    if kind == "state4":
        return _object(tuple((k, "num") for k in ("x_r", "y_r", "psi1", "psi2")))
    if kind == "input2":
        return _object((("v_r", "num"), ("delta_f", "num")))
    raise ValueError(f"unknown field kind {kind!r}")


def custom_schema(name: str) -> dict:
    """The JSON Schema of a ``trailer_stack.<name>`` message."""
    desc, fields = next((d, f) for n, d, f in CUSTOM_SCHEMAS if n == name)
    return {"title": SCHEMA_PREFIX + name, "description": desc, **_object(fields)}


def foxglove_schema(name: str) -> bytes:
    """The packaged JSON Schema text of ``foxglove.<name>``."""
    return (resources.files("stack.sinks") / "foxglove_schemas" / f"foxglove.{name}.json").read_bytes()


def schema_data(name: str) -> bytes:
    """The JSON Schema a channel of schema ``name`` (``foxglove.*`` or ``trailer_stack.*``) declares, as bytes."""
    if name.startswith(SCHEMA_PREFIX):
        return json.dumps(custom_schema(name[len(SCHEMA_PREFIX):]), indent=1).encode()
    return foxglove_schema(name[len("foxglove."):])


class ChannelMirror(Protocol):
    """Where else a :class:`McapSink` sends its channels and messages (the live Foxglove server)."""

    def add_channel(self, topic: str, schema_name: str, schema_encoding: str, schema: bytes, message_encoding: str,
                    metadata: dict[str, str]) -> None:
        """A channel, declared as in the file."""
        ...

    def log(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One message on a channel declared before, encoded as in the file."""
        ...


def _f(v) -> float | None:
    """A JSON-safe float: JSON has no NaN or infinity."""
    v = float(v)
    return v if math.isfinite(v) else None


def _rows(a) -> list:
    """A float array as nested lists, non-finite values as None."""
    a = np.asarray(a, dtype=float)
    if np.isfinite(a).all():
        return a.tolist()
    return np.where(np.isfinite(a), a, None).tolist()


def _stamp(t: float) -> dict:
    ns = max(0, int(round(t * 1e9)))
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def _ns(t: float) -> int:
    return max(0, int(round(t * 1e9)))


def _colour(rgb, a: float = 1.0) -> dict:
    return {"r": float(rgb[0]), "g": float(rgb[1]), "b": float(rgb[2]), "a": float(a)}


def run_colour(run: str) -> tuple[float, float, float]:
    """A run's colour in the Foxglove scene (0..1 RGB)."""
    return next((c for r, c in RUN_COLOURS if r == run), OTHER_RUN_COLOUR)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0, yaw: float = 0.0) -> dict:
    return {"position": {"x": float(x), "y": float(y), "z": float(z)},
            "orientation": {"x": 0.0, "y": 0.0, "z": math.sin(0.5 * yaw), "w": math.cos(0.5 * yaw)}}


def _points(xy, digits: int | None = None) -> list:
    """Points ``[n, 2]`` as foxglove.Point3 dicts on the ground plane."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    if digits is not None:
        xy = np.round(xy, digits)
    return [{"x": px, "y": py, "z": 0.0} for px, py in xy.tolist()]


def _line(kind: int, points: list, rgb, thickness: float, a: float = 1.0, indices: list | None = None) -> dict:
    """A foxglove.LinePrimitive in the parent frame; thickness in metres."""
    return {"type": kind, "pose": _pose(), "thickness": thickness, "scale_invariant": False, "points": points,
            "color": _colour(rgb, a), "colors": [], "indices": indices or []}


def _entity(t: float, ident: str, lines: list = (), spheres: list = (), arrows: list = (), texts: list = ()) -> dict:
    """A foxglove.SceneEntity in the map frame that lives until replaced (lifetime 0)."""
    return {"timestamp": _stamp(t), "frame_id": MAP_FRAME, "id": ident, "lifetime": {"sec": 0, "nsec": 0},
            "frame_locked": False, "metadata": [], "arrows": list(arrows), "cubes": [], "spheres": list(spheres),
            "cylinders": [], "lines": list(lines), "triangles": [], "texts": list(texts), "models": []}


def _sphere(x: float, y: float, d: float, rgb) -> dict:
    return {"pose": _pose(x, y), "size": {"x": d, "y": d, "z": d}, "color": _colour(rgb)}


def _grid(t: float, grid, values: np.ndarray, z: float) -> dict:
    """A foxglove.Grid of uint8 cells; row 0 is the grid's lowest row, as in Foxglove's layout."""
    ny, nx = values.shape
    return {"timestamp": _stamp(t), "frame_id": MAP_FRAME, "pose": _pose(grid.origin[0], grid.origin[1], z),
            "column_count": int(nx), "cell_size": {"x": float(grid.resolution), "y": float(grid.resolution)},
            "row_stride": int(nx), "cell_stride": 1, "fields": [{"name": "occupied", "offset": 0, "type": UINT8}],
            "data": base64.b64encode(np.ascontiguousarray(values, dtype=np.uint8).tobytes()).decode("ascii")}


def plan_message(t, plan) -> dict:
    """The ``trailer_stack.Plan`` message of a plan whose times are ``t`` (its own, or shifted to the run's clock)."""
    return {"t": _rows(t), "x": _rows(plan.x), "u": _rows(plan.u), "gear": [int(g) for g in np.asarray(plan.gear)],
            "steer": [] if plan.steer is None else _rows(plan.steer), "status": plan.refinement_status}


def _tree_lines(tree_xy: np.ndarray, rgb, a: float) -> dict:
    """All primitives of one kind as one LINE_LIST: few JSON objects however many primitives were explored.

    Each primitive is thinned to at most four samples and rounded to the millimetre: the drawing cannot show
    more, and a full-size tree of 10^5 primitives would otherwise be tens of megabytes of JSON.
    """
    p, s = tree_xy.shape[:2]
    keep = np.unique(np.linspace(0, s - 1, min(s, 4)).round().astype(int))
    xy = tree_xy[:, keep, :]
    m = len(keep)
    seg = np.stack((np.arange(m - 1), np.arange(1, m)), axis=-1).reshape(-1)
    indices = (np.arange(p)[:, None] * m + seg[None, :]).reshape(-1).tolist()
    return _line(LINE_LIST, _points(xy.reshape(-1, 2), digits=3), rgb, 0.02, a, indices)


class McapSink:
    """Writes ``recording.mcap`` incrementally (zstd chunks with CRCs, a data CRC, indexes and a summary).

    A :class:`stack.core.records.Sink`. Chunks reach the file as they fill, so a run killed outright leaves
    everything but the last chunk recoverable (``rerun mcap check --recover``); ``close`` writes the summary.
    A ``mirror`` (the live Foxglove server) gets every channel as it is registered and every message as it is
    written, the same bytes at the same log time.
    """

    def __init__(self, path: Path, chunk_size: int = 256 * 1024, mirror: ChannelMirror | None = None):
        self._mirror = mirror
        self._file = open(Path(path), "wb")
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.ZSTD,
                              enable_crcs=True, enable_data_crcs=True)
        self._writer.start(profile="", library=f"trailer-stack (mcap-python {mcap.__version__})")
        self._schema_ids: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self._vehicle = None
        self._believed = None
        self._last_trailer: dict[str, np.ndarray] = {}
        self._has_horizon: set[str] = set()
        self._moving: tuple = ()
        self._closed = False

    # -- Sink protocol -------------------------------------------------------------------------------------

    def begin(self, context: RunContext) -> None:
        """Write the scenario metadata and the static scene at time 0."""
        self._vehicle = context.rig  # the runs are drawn as the simulated rig; the plans as the believed one
        self._believed = context.vehicle
        self._moving = context.world.moving
        w = self._writer
        w.add_metadata("scenario", {"name": context.scenario_name, "seed": str(context.seed),
                                    "runs": json.dumps(list(context.runs)), "resolved_yaml": context.resolved_yaml})
        w.add_metadata("goal", {"json": json.dumps(json_ready(dataclasses.asdict(context.goal)))})
        w.add_metadata("vehicle", {"json": json.dumps(json_ready(dataclasses.asdict(context.vehicle)))})
        grid, inflated = context.grid, context.inflated
        occ = np.asarray(grid.occupied, dtype=bool)
        self._publish("/map/occupancy", "foxglove.Grid", 0.0, _grid(0.0, grid, np.where(occ, 100, 0), z=-0.02))
        self._publish("/map/inflated", "foxglove.Grid", 0.0,
                      _grid(0.0, inflated, np.where(np.asarray(inflated.occupied, dtype=bool), 100, 0), z=-0.04))
        self._publish("/map/scene", "foxglove.SceneUpdate", 0.0, {"deletions": [], "entities": self._map_entities(
            context)})
        self._publish("/plan/explored", "foxglove.SceneUpdate", 0.0, {"deletions": [], "entities": [
            self._explored_entity(context.explored)]})
        plan = context.plan
        if plan is not None:
            p = context.vehicle
            lines = [_line(LINE_STRIP, _points(plan.x[:, :2]), (0.8, 0.6, 0.25), 0.05),
                     _line(LINE_STRIP, _points(trailer_axle(plan.x, p)), (0.12, 0.6, 0.28), 0.05)]
            if plan.search is not None:  # the Hybrid A* path the plan was refined from, thin and grey
                lines.append(_line(LINE_STRIP, _points(trailer_axle(plan.search.x, p)), (0.6, 0.6, 0.6), 0.02))
            self._publish("/plan/scene", "foxglove.SceneUpdate", 0.0, {"deletions": [], "entities": [_entity(
                0.0, "plan", lines=lines)]})
            self._publish("/plan/states", SCHEMA_PREFIX + "Plan", 0.0, plan_message(plan.t, plan))

    def step(self, record: StepRecord) -> None:
        """Write one tick of one run to every per-tick topic, and the plan it adopted, if it replanned."""
        p, run, t = self._vehicle, record.run, float(record.t)
        x_arr = np.asarray(record.x, dtype=float)
        # One call per geometry function for everything this tick draws: numpy's per-call cost dominates here.
        axles = trailer_axle(np.stack((x_arr, np.asarray(record.x_reference, dtype=float))), p).tolist()
        tr, tr_ref = axles
        x, xm, xr = x_arr.tolist(), np.asarray(record.x_measured, dtype=float).tolist(), \
            np.asarray(record.x_reference, dtype=float).tolist()
        uc, ua = np.asarray(record.u_command, dtype=float).tolist(), np.asarray(record.u_applied, dtype=float).tolist()
        tick = {"k": int(record.k), "t": _f(t)}
        d = record.diagnostics
        self._publish(f"/{run}/state", SCHEMA_PREFIX + "State", t, {
            **tick, "x_r": _f(x[0]), "y_r": _f(x[1]), "psi1": _f(x[2]), "psi2": _f(x[3]),
            "hitch": _f(wrap_angle(x[2] - x[3])), "trailer_x": _f(tr[0]), "trailer_y": _f(tr[1]),
            "measured": {"x_r": _f(xm[0]), "y_r": _f(xm[1]), "psi1": _f(xm[2]), "psi2": _f(xm[3])}}, run)
        self._publish(f"/{run}/input", SCHEMA_PREFIX + "Input", t, {
            **tick, "command": {"v_r": _f(uc[0]), "delta_f": _f(uc[1])},
            "applied": {"v_r": _f(ua[0]), "delta_f": _f(ua[1])}}, run)
        self._publish(f"/{run}/reference", SCHEMA_PREFIX + "Reference", t, {
            **tick, "x_r": _f(xr[0]), "y_r": _f(xr[1]), "psi1": _f(xr[2]), "psi2": _f(xr[3]),
            "trailer_x": _f(tr_ref[0]), "trailer_y": _f(tr_ref[1])}, run)
        self._publish(f"/{run}/errors", SCHEMA_PREFIX + "Errors", t, {
            **tick, "e_ct": _f(record.e_ct), "e_yaw": _f(record.e_yaw), "clearance": _f(record.clearance),
            "moving_clearance": _f(record.moving_clearance), "safety_clearance": _f(record.safety_clearance)}, run)
        self._publish(f"/{run}/solver", SCHEMA_PREFIX + "Solver", t, {
            **tick, "solve_ms": _f(d.solve_ms), "iterations": int(d.iterations), "status": str(d.status),
            "failed": bool(d.failed), "bias_estimate": _f(d.bias_estimate),
            "predicted": [] if d.predicted is None else _rows(d.predicted),
            "reference": [] if d.reference is None else _rows(d.reference), "yielding": bool(d.yielding)}, run)
        if d.geometry is not None:
            self._publish(f"/{run}/geometry", SCHEMA_PREFIX + "Geometry", t,
                          {**tick, **{c: _f(v) for c, v in zip(GEOMETRY_COLUMNS, d.geometry.row())}}, run)
        stamp = _stamp(t)
        for body, ox, oy, yaw in (("car", x[0], x[1], x[2]), ("trailer", tr[0], tr[1], x[3])):
            pose = _pose(ox, oy, 0.0, yaw)
            self._publish(f"/{run}/tf/{body}", "foxglove.FrameTransform", t, {
                "timestamp": stamp, "parent_frame_id": MAP_FRAME, "child_frame_id": f"{run}/{body}",
                "translation": pose["position"], "rotation": pose["orientation"]}, run)
        entities = self._run_entities(run, record, x_arr, tr)
        # The moving obstacles where they are at this tick, in each run's scene (the runs share the clock).
        entities += [_entity(t, f"{run}/moving/{o.name}", lines=[_line(LINE_LOOP, _points(o.polygon_at(t)),
                                                                        MOVING_COLOUR, 0.08)])
                     for o in self._moving]
        if record.replan is not None:
            plan = record.replan
            # As the loop adopts it (Reference.of_plan(plan, believed, t0=t)): its times from this tick's.
            self._publish(f"/{run}/replan", SCHEMA_PREFIX + "Plan", t, plan_message(np.asarray(plan.t) + t, plan), run)
            entities.append(_entity(t, f"{run}/replan", lines=[_line(LINE_STRIP, _points(trailer_axle(
                np.asarray(plan.x, dtype=float), self._believed)), REPLAN_COLOUR, 0.06)]))
        if record.stop is not None:
            stop = record.stop
            self._publish(f"/{run}/safety", SCHEMA_PREFIX + "SafetyStop", t, {
                **tick, "clearance": _f(stop.clearance), "travel": _f(stop.travel), "reason": str(stop.reason),
                "trailer_x": _f(tr[0]), "trailer_y": _f(tr[1])}, run)
        self._publish(f"/{run}/scene", "foxglove.SceneUpdate", t, {"deletions": [], "entities": entities}, run)

    def end_run(self, result: RunResult, metrics: dict) -> None:
        """Record how the run ended and the loop's metrics for it."""
        self._writer.add_metadata(f"run/{result.run}", {
            "outcome": result.outcome, "ticks": str(len(result.t)), "stopped_reason": result.stopped_reason,
            "metrics_json": json.dumps(json_ready(metrics))})

    def close(self, metrics: dict) -> None:
        """Write the final metrics, the summary and the footer; safe to call twice."""
        if self._closed:
            return
        self._closed = True
        try:
            try:
                self._writer.add_metadata("metrics", {"json": json.dumps(json_ready(metrics))})
            finally:
                self._writer.finish()
        finally:
            self._file.close()

    # -- helpers -------------------------------------------------------------------------------------------

    def _schema_id(self, name: str) -> int:
        if name not in self._schema_ids:
            self._schema_ids[name] = self._writer.register_schema(name, "jsonschema", schema_data(name))
        return self._schema_ids[name]

    def _publish(self, topic: str, schema: str, t: float, message: dict, run: str = "") -> None:
        cid = self._channels.get(topic)
        if cid is None:
            metadata = {"run": run} if run else {}
            cid = self._writer.register_channel(topic, "json", self._schema_id(schema), metadata=metadata)
            self._channels[topic] = cid
            if self._mirror is not None:
                self._mirror.add_channel(topic, schema, "jsonschema", schema_data(schema), "json", metadata)
        seq = self._sequence.get(cid, 0)
        self._sequence[cid] = seq + 1
        data = json.dumps(message, separators=(",", ":"), allow_nan=False).encode()
        self._writer.add_message(cid, log_time=_ns(t), data=data, publish_time=_ns(t), sequence=seq)
        if self._mirror is not None:
            self._mirror.log(topic, data, _ns(t))

    def _map_entities(self, context: RunContext) -> list:
        x0, y0, x1, y1 = context.world.bounds
        g = context.goal
        goal = _entity(0.0, "goal", spheres=[_sphere(g.x, g.y, 0.3, (0.86, 0.0, 0.78))], arrows=[{
            "pose": _pose(g.x, g.y, 0.0, g.yaw), "shaft_length": 1.2, "shaft_diameter": 0.08, "head_length": 0.3,
            "head_diameter": 0.25, "color": _colour((0.86, 0.0, 0.78))}])
        bounds = _entity(0.0, "bounds", lines=[_line(LINE_LOOP, _points([[x0, y0], [x1, y0], [x1, y1], [x0, y1]]),
                                                     (0.5, 0.5, 0.5), 0.05)])
        obstacles = _entity(0.0, "obstacles", lines=[_line(LINE_LOOP, _points(o), (0.9, 0.9, 0.9), 0.06)
                                                     for o in context.world.obstacles])
        return [bounds, obstacles, goal]

    def _explored_entity(self, tree) -> dict:
        collided = np.asarray(tree.collided, dtype=bool)
        xy = np.asarray(tree.trailer_xy, dtype=float)
        lines = [_tree_lines(xy[mask], rgb, a) for mask, rgb, a in ((~collided, (0.25, 0.5, 0.9), 0.5),
                                                                    (collided, (0.9, 0.25, 0.25), 0.4)) if mask.any()]
        return _entity(0.0, "explored", lines=lines)

    def _run_entities(self, run: str, record: StepRecord, x: np.ndarray, tr: list) -> list:
        p, t, rgb = self._vehicle, float(record.t), run_colour(run)
        light = tuple(c + (1.0 - c) * 0.4 for c in rgb)
        prev = self._last_trailer.get(run, tr)
        self._last_trailer[run] = tr
        # numpy, not the compiled body_polygons: its first call in a sink process costs 0.2-0.5 s (numba's
        # typing, measured), 424 ticks of numpy a few milliseconds.
        car, trailer = car_polygon(x, p), trailer_polygon(x, p)
        hx, hy = hitch_point(x, p).tolist()
        entities = [
            _entity(t, f"{run}/car", lines=[_line(LINE_LOOP, _points(car), rgb, 0.06)]),
            _entity(t, f"{run}/trailer", lines=[_line(LINE_LOOP, _points(trailer), light, 0.06)]),
            _entity(t, f"{run}/hitch", spheres=[_sphere(hx, hy, 0.2, rgb)]),
            # A new id per tick: the segments stay (lifetime 0) and add up to the driven trace, O(1) per tick.
            _entity(t, f"{run}/trace/{record.k}", lines=[_line(LINE_STRIP, _points([prev, tr]), rgb, 0.05)]),
        ]
        d = record.diagnostics
        if d.predicted is not None or run in self._has_horizon:
            self._has_horizon.add(run)
            # Empty entities replace a stale horizon when a tick has none.
            lines = {}
            for name, states, colour in (("horizon", d.predicted, (0.9, 0.12, 0.12)),
                                         ("reference_window", d.reference, (0.08, 0.7, 0.7))):
                lines[name] = [] if states is None else [
                    _line(LINE_STRIP, _points(trailer_axle(np.asarray(states, dtype=float), p)), colour, 0.07)]
            entities += [_entity(t, f"{run}/{name}", lines=v) for name, v in lines.items()]
        return entities
