"""``stack-metrics PATH...``: tracking-error metrics recomputed from recording.mcap logs alone, as CSV or JSON.

PATH is a ``.mcap`` file or a folder searched recursively (a run folder, or a folder of many runs). One row per
run and controller. ``--check`` compares the recomputed numbers with the ``metrics.json`` beside each log (or,
without one, with the metrics the log recorded) and fails when they disagree.

The per-tick cross-track error, yaw error and clearance are not taken from the log's error channel: they are
recomputed from the logged true states, the logged plans (the initial one until a run's first replan, then each
plan it adopted from its adoption tick on) and the map and model error of the logged resolved scenario, so
``--check`` also catches a wrong error computation in the live loop. ``replans`` counts the plans a run adopted. The
distance to moving obstacles is recomputed the same way, from the resolved scenario's trajectories.

A CLI: the only place here that prints and returns exit codes.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import sys
from pathlib import Path

import numpy as np
import yaml

from stack.core.moving import moving_clearances, touched
from stack.core.records import RunResult
from stack.core.rig import actual_vehicle
from stack.core.vehicle import VehicleParams
from stack.metrics import PlanSegment, geometry_metrics, result_metrics, tick_errors
from stack.scenario import Scenario, ScenarioError, parse
from stack.sinks.files import json_ready
from stack.sinks.mcap_read import PLAN_TOPIC, LogFormatError, LoggedRun, LoggedSession, read_session

EXIT_OK, EXIT_MISMATCH, EXIT_INPUT = 0, 1, 2

ID_KEYS = ("path", "scenario", "seed", "run", "outcome", "ticks")
"""The first columns of every row; the metrics follow in the order :func:`stack.metrics.run_metrics` gives them."""


def logged_scenario(session: LoggedSession) -> Scenario:
    """The resolved scenario the log carries (its map and model error); :class:`LogFormatError` if unreadable."""
    try:
        return parse(yaml.safe_load(session.resolved_yaml), source=f"{session.path} metadata 'scenario'")
    except (ScenarioError, yaml.YAMLError) as e:
        raise LogFormatError(f"{session.path}: the resolved scenario it logged does not read back, so its errors "
                             f"cannot be recomputed ({e})") from e


def simulated_rig(session: LoggedSession, scenario: Scenario) -> VehicleParams:
    """The rig the plant simulated: the believed one (the logged ``vehicle``) plus the scenario's model error."""
    return actual_vehicle(session.vehicle, scenario.disturbances.model_error)


def plan_segments(session: LoggedSession, run: LoggedRun) -> list[PlanSegment]:
    """The plans a logged run tracked, in order: the initial plan, then each replan from the tick that adopted it."""
    plan = session.plan
    if plan is None:
        raise LogFormatError(f"{session.path}: no {PLAN_TOPIC} message, so the errors cannot be recomputed")
    segments = [PlanSegment(float(plan.t[0]) if len(plan.t) else 0.0, plan.t, plan.x, plan.u)]
    for i, r in enumerate(run.replans):
        if len(r.t) == 0:
            raise LogFormatError(f"{session.path}: run {run.result.run}: replan {i + 1} has no samples")
        segments.append(PlanSegment(float(r.t[0]), r.t, r.x, r.u))
    return segments


def recomputed_result(session: LoggedSession, run: LoggedRun, scenario: Scenario) -> RunResult:
    """The logged run with ``e_ct``, ``e_yaw``, ``clearance`` and the distance to the moving obstacles recomputed as
    the live loop computes them, and, for a collision, what it touched.

    From the logged true states against the logged plans, piecewise (:func:`plan_segments`; references built with
    the believed rig, the logged ``vehicle``), each tick against the leg its delivered speed drove, with the
    simulated rig's geometry (:func:`simulated_rig`) and the scenario's map and moving obstacles. Whether the
    controller waited for them is the log's own (``yielding`` in the solver channel).
    """
    rig, r = simulated_rig(session, scenario), run.result
    e_ct, e_yaw, clearance = tick_errors(r.t, r.x, plan_segments(session, run), scenario.world, session.vehicle, rig,
                                         r.u_applied[:, 0], scenario.sim.stop_speed)
    moving = scenario.world.moving
    distances = [moving_clearances(x, rig, moving, t) for t, x in zip(r.t, r.x)] if moving else []
    nearest = np.array([d.min() for d in distances]) if moving else np.full(len(r.t), np.inf)
    hit = touched(r.x[-1], rig, scenario.world.obstacles, moving, distances[-1] if distances else np.zeros(0)) \
        if r.outcome == "collision" and len(r.t) else ""
    return dataclasses.replace(r, e_ct=e_ct, e_yaw=e_yaw, clearance=clearance, moving_clearance=nearest, hit=hit)


def logged_run_metrics(session: LoggedSession, run: LoggedRun, scenario: Scenario) -> dict:
    """The metrics of one logged run: the recomputed arrays go through the one definition that also writes
    metrics.json (:func:`stack.metrics.result_metrics`, with the simulated rig, as the pipeline calls it), so
    the two cannot drift apart; then ``replans``, the number of plans the run adopted (as the pipeline adds it)."""
    result = recomputed_result(session, run, scenario)
    return {**result_metrics(result, session.goal, simulated_rig(session, scenario)),
            "replans": int(len(run.replans))}


def session_rows(session: LoggedSession) -> list[dict]:
    """One row per run: :data:`ID_KEYS`, then the metrics; :class:`LogFormatError` when they cannot be computed."""
    if not session.runs:
        return []
    scenario = logged_scenario(session)
    rows = []
    for run in session.runs:
        row = {"path": str(session.path), "scenario": session.scenario_name, "seed": session.seed,
               "run": run.result.run, "outcome": run.result.outcome, "ticks": len(run.result.t)}
        row.update(logged_run_metrics(session, run, scenario))
        geometry = geometry_metrics(run.result, session.vehicle, simulated_rig(session, scenario),
                                    scenario.sensors.hitch_angle.bias)
        if geometry is not None:
            row.update({f"geometry_{part}": values for part, values in geometry.items()})
        rows.append(row)
    return rows


def find_logs(paths: list[str]) -> tuple[list[Path], list[str]]:
    """The .mcap files named or found under folders (sorted), and the arguments that were neither."""
    found, bad = [], []
    for arg in paths:
        p = Path(arg)
        if p.is_dir():
            found.extend(sorted(q for q in p.rglob("*.mcap") if q.is_file()))
        elif p.is_file() and p.suffix == ".mcap":
            found.append(p)
        else:
            bad.append(arg)
    return list(dict.fromkeys(found)), bad


def _flat(row: dict) -> dict:
    """CSV cells: the nested solve-time statistics as solve_time_ms_median etc., NaN as empty."""
    out = {}
    for k, v in json_ready(row).items():
        if isinstance(v, dict):
            out.update({f"{k}_{sub}": ("" if x is None else x) for sub, x in v.items()})
        else:
            out[k] = "" if v is None else v
    return out


def to_csv(rows: list[dict]) -> str:
    """Rows as CSV text with a header: the union of the rows' columns, in order of first appearance."""
    flat = [_flat(r) for r in rows]
    fields = list(dict.fromkeys([*ID_KEYS, *(k for r in flat for k in r)]))
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields, lineterminator="\n", restval="")
    w.writeheader()
    w.writerows(flat)
    return buf.getvalue()


def _same(a, b, rel: float = 1e-9, abs_: float = 1e-12) -> bool:
    """Equal up to float round-off (JSON text and a recomputation may differ in the last bits)."""
    if isinstance(a, dict) or isinstance(b, dict):
        return isinstance(a, dict) and isinstance(b, dict) and a.keys() == b.keys() and all(
            _same(a[k], b[k], rel, abs_) for k in a)
    if isinstance(a, list) or isinstance(b, list):
        return isinstance(a, list) and isinstance(b, list) and len(a) == len(b) and all(
            _same(x, y, rel, abs_) for x, y in zip(a, b))
    if isinstance(a, (bool, str)) or isinstance(b, (bool, str)) or a is None or b is None:
        return a == b
    return math.isclose(float(a), float(b), rel_tol=rel, abs_tol=abs_)


def compare(row: dict, expected: dict) -> list[str]:
    """Every metric of ``expected`` that the recomputed row lacks or disagrees with, as readable lines."""
    got = json_ready(row)
    return [f"{k}: log {got.get(k, '<missing>')!r} != recorded {v!r}" for k, v in expected.items()
            if k not in got or not _same(got[k], v)]


def expected_metrics(session: LoggedSession, run: LoggedRun) -> tuple[str, dict] | None:
    """What to check a run against: metrics.json beside the log, else what the log recorded."""
    mj = session.path.parent / "metrics.json"
    if mj.is_file():
        runs = json.loads(mj.read_text(encoding="utf-8")).get("runs", {})
        if run.result.run in runs:
            return str(mj), runs[run.result.run]
    if session.metrics and run.result.run in session.metrics.get("runs", {}):
        return f"{session.path} metadata 'metrics'", session.metrics["runs"][run.result.run]
    if run.recorded_metrics is not None:
        return f"{session.path} metadata 'run/{run.result.run}'", run.recorded_metrics
    return None


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="stack-metrics", description=__doc__.splitlines()[0])
    ap.add_argument("paths", nargs="+", metavar="PATH", help=".mcap files or folders searched recursively")
    out = ap.add_mutually_exclusive_group()
    out.add_argument("--csv", metavar="FILE", help="write CSV to FILE (default: CSV on stdout)")
    out.add_argument("--json", action="store_true", help="write JSON (a list of rows) to stdout instead of CSV")
    ap.add_argument("--check", action="store_true",
                    help="fail (exit 1) when a run's numbers differ from its metrics.json or recorded metrics")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    args = _parser().parse_args(argv)
    logs, bad = find_logs(args.paths)
    for arg in bad:
        print(f"error: {arg}: not a .mcap file or a folder", file=sys.stderr)
    if not logs and not bad:
        print("error: no .mcap files found", file=sys.stderr)
    rows, code = [], EXIT_INPUT if bad or not logs else EXIT_OK
    for path in logs:
        try:
            session = read_session(path)
            session_table = session_rows(session)
        except (LogFormatError, OSError) as e:
            print(f"error: {path}: {e}", file=sys.stderr)
            code = EXIT_INPUT
            continue
        for run, row in zip(session.runs, session_table):
            rows.append(row)
            if args.check:
                target = expected_metrics(session, run)
                if target is None:
                    print(f"check: {path} {run.result.run}: nothing recorded to compare with", file=sys.stderr)
                    continue
                diffs = compare(row, target[1])
                for d in diffs:
                    print(f"mismatch: {path} {run.result.run} vs {target[0]}: {d}", file=sys.stderr)
                if diffs and code == EXIT_OK:
                    code = EXIT_MISMATCH
    if args.json:
        text, dest = json.dumps(json_ready(rows), indent=2) + "\n", None
    else:
        text, dest = to_csv(rows), args.csv
    if dest:
        Path(dest).write_text(text, encoding="utf-8")
    else:
        sys.stdout.write(text)
    return code


if __name__ == "__main__":
    sys.exit(main())
