"""Reading back what :class:`stack.sinks.mcap_sink.McapSink` wrote: runs, plan and replans as arrays, as logged.

The reader is the other half of the writer's format, so it lives beside it; metrics are computed elsewhere
(``stack-metrics``) from what this returns.
"""

from __future__ import annotations

import dataclasses
import json
import struct
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.reader import make_reader
from zstandard import ZstdError

from stack.core.config import Goal, GoalTolerance
from stack.core.records import GEOMETRY_COLUMNS, RunResult, Stop
from stack.core.vehicle import VehicleParams
from stack.sinks.mcap_sink import SCHEMA_PREFIX

PLAN_TOPIC = "/plan/states"
"""Where the writer logs the plan's arrays (one message)."""
SAFETY = "safety"
GEOMETRY = "geometry"
"""``/<run>/geometry``: the observer's estimate, one message per tick that has one."""
"""``/<run>/safety``: where the writer logs each stop of the safety layer (one message per stop)."""
REPLAN = "replan"
"""``/<run>/replan``: where the writer logs each plan a run adopted mid-run (one message per replan)."""
UNFINISHED = "interrupted"
"""The outcome given to a run whose ``run/<label>`` record is missing (the writer stopped before end_run)."""


class LogFormatError(ValueError):
    """A file that is not a readable recording.mcap of this stack; names the file and what is wrong."""


@dataclass(frozen=True, slots=True)
class LoggedPlan:
    """A plan as logged: the one the runs started on (``/plan/states``), or one a run adopted (``/<run>/replan``)."""

    t: np.ndarray
    """``[N]`` sample times [s]; a replan's on the run's clock, ``t[0]`` the time of the tick that adopted it."""
    x: np.ndarray
    """``[N, 4]`` planned states."""
    u: np.ndarray
    """``[N, 2]`` planned inputs (v_r, delta_f)."""
    gear: np.ndarray
    """``[N]`` gear (-1 reverse, +1 forward, 0 rest)."""
    steer: np.ndarray | None = None
    """``[N]`` the steering actuator's angle per sample [rad], None when the plan had none (or the log predates it)."""


@dataclass(frozen=True, slots=True)
class LoggedRun:
    """One run as logged."""

    result: RunResult
    """The run's arrays as logged (the error channel's too); ``outcome`` from its ``run/<label>`` record,
    ``replan_times`` from its replans."""
    x_reference: np.ndarray
    """``[N, 4]`` the time-indexed reference state per tick."""
    finished: bool
    """False when the log ends before the run's end record."""
    recorded_metrics: dict | None
    """The metrics the loop passed to ``end_run``, when it got that far."""
    replans: tuple[LoggedPlan, ...] = ()
    """The plans the run adopted mid-run, in the order it adopted them (times on the run's clock)."""


@dataclass(frozen=True, slots=True)
class LoggedSession:
    """Everything one recording.mcap holds that metrics need."""

    path: Path
    """The file read."""
    scenario_name: str
    """Scenario name."""
    seed: int
    """Disturbance seed."""
    resolved_yaml: str
    """The resolved scenario text."""
    goal: Goal
    """The goal, rebuilt from the ``goal`` record."""
    vehicle: VehicleParams
    """The rig, rebuilt from the ``vehicle`` record."""
    runs: tuple[LoggedRun, ...]
    """Runs in the order they were announced."""
    metrics: dict | None
    """The final metrics written on close, when the writer got that far."""
    plan: LoggedPlan | None = None
    """The plan, None when none was logged (planning failed, or the writer stopped before it)."""


def _known_fields(cls, values: dict) -> dict:
    """Only the keys ``cls`` has: a log from an older or newer stack may carry fields this one lacks."""
    names = {f.name for f in dataclasses.fields(cls)}
    return {k: v for k, v in values.items() if k in names}


def _goal(values: dict) -> Goal:
    tol = GoalTolerance(**_known_fields(GoalTolerance, values.get("tolerance") or {}))
    return Goal(**{**_known_fields(Goal, values), "tolerance": tol})


def _num(v) -> float:
    """null (a non-finite float on the way in) back to NaN."""
    return np.nan if v is None else float(v)


def _per_tick(messages: dict[str, list[dict]], topic: str) -> list[dict]:
    return sorted(messages.get(topic, []), key=lambda m: m["k"])


def _plan(message: dict) -> LoggedPlan:
    def rows(key, width):
        return np.array([[_num(v) for v in r] for r in message[key]], dtype=float).reshape(-1, width)

    steer = message.get("steer") or None  # empty: the plan had no actuator state; absent: an older log
    return LoggedPlan(t=np.array([_num(v) for v in message["t"]], dtype=float), x=rows("x", 4), u=rows("u", 2),
                      gear=np.array(message["gear"], dtype=int),
                      steer=None if steer is None else np.array([_num(v) for v in steer], dtype=float))


def _replans(messages: dict[str, list[dict]], label: str) -> tuple[LoggedPlan, ...]:
    """A run's replans in adoption order (a replan's first sample time is the tick that adopted it)."""
    plans = [_plan(m) for m in messages.get(f"/{label}/{REPLAN}", [])]
    return tuple(sorted(plans, key=lambda p: p.t[0] if len(p.t) else np.inf))


def _run(label: str, messages: dict[str, list[dict]], end: dict | None, path: Path) -> LoggedRun:
    state = _per_tick(messages, f"/{label}/state")
    inputs = _per_tick(messages, f"/{label}/input")
    ref = _per_tick(messages, f"/{label}/reference")
    errors = _per_tick(messages, f"/{label}/errors")
    solver = _per_tick(messages, f"/{label}/solver")
    # A tick is written topic by topic; an interrupted writer can leave the last tick on only some of them.
    n = min(len(state), len(inputs), len(ref), len(errors), len(solver))
    keys = ("x_r", "y_r", "psi1", "psi2")
    replans = _replans(messages, label)

    def states(rows, sub=None):
        return np.array([[_num((r[sub] if sub else r)[k]) for k in keys] for r in rows[:n]]).reshape(n, 4)

    def pairs(sub):
        return np.array([[_num(r[sub]["v_r"]), _num(r[sub]["delta_f"])] for r in inputs[:n]]).reshape(n, 2)

    def col(rows, key, dtype=float):
        return np.array([_num(r[key]) if dtype is float else r[key] for r in rows[:n]], dtype=dtype)

    if end is not None and int(end["ticks"]) != n:
        raise LogFormatError(f"{path}: run {label}: {n} ticks logged but its end record says {end['ticks']}")
    result = RunResult(run=label, t=col(state, "t"), x=states(state), x_measured=states(state, "measured"),
                       u_command=pairs("command"), u_applied=pairs("applied"), e_ct=col(errors, "e_ct"),
                       e_yaw=col(errors, "e_yaw"), clearance=col(errors, "clearance"),
                       solve_ms=col(solver, "solve_ms"), iterations=col(solver, "iterations", int),
                       failed=col(solver, "failed", bool), outcome=end["outcome"] if end else UNFINISHED,
                       moving_clearance=col(errors, "moving_clearance") if errors and "moving_clearance" in errors[0]
                       else np.full(n, np.inf),
                       yielding=col(solver, "yielding", bool) if solver and "yielding" in solver[0]
                       else np.zeros(n, dtype=bool),
                       replan_times=np.array([p.t[0] for p in replans if len(p.t)], dtype=float),
                       stops=tuple(Stop(_num(m["t"]), _num(m["clearance"]), _num(m["travel"]), m["reason"])
                                   for m in messages.get(f"/{label}/{SAFETY}", [])),
                       stopped_reason=(end or {}).get("stopped_reason", ""),
                       safety_clearance=col(errors, "safety_clearance") if errors and "safety_clearance" in errors[0]
                       else np.full(n, np.inf))
    geometry = np.full((n, len(GEOMETRY_COLUMNS)), np.nan)
    for m in messages.get(f"/{label}/{GEOMETRY}", []):
        if int(m["k"]) < n:
            geometry[int(m["k"])] = [_num(m[c]) for c in GEOMETRY_COLUMNS]
    result = dataclasses.replace(result, geometry=geometry)
    recorded = json.loads(end["metrics_json"]) if end and "metrics_json" in end else None
    return LoggedRun(result=result, x_reference=states(ref), finished=end is not None, recorded_metrics=recorded,
                     replans=replans)


# What mcap and its decompressors raise on a damaged or foreign file (CRC failures are ValueErrors).
_DAMAGED = (McapError, ValueError, EOFError, struct.error, ZstdError)


def read_session(path: Path, validate_crcs: bool = True) -> LoggedSession:
    """Read a recording.mcap: metadata, then every per-tick custom channel, decoded and ordered by tick.

    Raises :class:`LogFormatError` for a file that is damaged or not a recording of this stack.
    """
    path = Path(path)
    try:
        return _read(path, validate_crcs)
    except LogFormatError:
        raise
    except _DAMAGED as e:
        raise LogFormatError(f"{path}: unreadable MCAP ({type(e).__name__}: {e})") from e


def _read(path: Path, validate_crcs: bool) -> LoggedSession:
    with open(path, "rb") as f:
        reader = make_reader(f, validate_crcs=validate_crcs)
        meta = {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        missing = [k for k in ("scenario", "goal", "vehicle") if k not in meta]
        if missing:
            raise LogFormatError(f"{path}: no {', '.join(missing)} metadata (the run stopped before its scene was "
                                 "logged, or this is not a recording of this stack)")
        scenario = meta["scenario"]
        labels = tuple(json.loads(scenario["runs"]))
        topics = [f"/{label}/{name}" for label in labels for name in ("state", "input", "reference", "errors",
                                                                       "solver", REPLAN, SAFETY, GEOMETRY)] + [PLAN_TOPIC]
        messages: dict[str, list[dict]] = {}
        for schema, channel, message in reader.iter_messages(topics=topics, log_time_order=False):
            if schema is None or not schema.name.startswith(SCHEMA_PREFIX):
                raise LogFormatError(f"{path}: topic {channel.topic} has schema "
                                     f"{schema.name if schema else None!r}")
            messages.setdefault(channel.topic, []).append(json.loads(message.data))
    runs = tuple(_run(label, messages, meta.get(f"run/{label}"), path) for label in labels
                 if f"/{label}/state" in messages or f"run/{label}" in meta)
    final = json.loads(meta["metrics"]["json"]) if "metrics" in meta else None
    plan = _plan(messages[PLAN_TOPIC][0]) if messages.get(PLAN_TOPIC) else None
    return LoggedSession(path=path, scenario_name=scenario["name"], seed=int(scenario["seed"]),
                         resolved_yaml=scenario.get("resolved_yaml", ""), goal=_goal(json.loads(meta["goal"]["json"])),
                         vehicle=VehicleParams(**_known_fields(VehicleParams, json.loads(meta["vehicle"]["json"]))),
                         runs=runs, metrics=final, plan=plan)
