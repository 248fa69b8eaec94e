"""The results table: one row per run, its parameters and its metrics flattened into columns.

Columns, in order: ``run`` (index), ``key``, ``status``, ``seed``, the start pose (``start.x``, ``start.y``,
``start.yaw_deg``, ``start.hitch_deg``; always there, for the success map), the other axis paths, then the
metrics of metrics.json as ``plan.*``, ``open_loop.*`` and ``closed_loop.*`` (nested keys joined with dots, e.g.
``closed_loop.solve_time_ms.p95``) plus ``open_loop.success`` and ``closed_loop.success``, then ``wall_s``,
``worker``, ``folder`` and ``error``. Values that are not scalars (an obstacle box) are JSON text.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Iterable

import pyarrow as pa
import pyarrow.csv as pacsv
import pyarrow.parquet as pq

from stack.sweep.execute import RUN_LABELS, success
from stack.sweep.expand import Run

START = ("x", "y", "yaw_deg", "hitch_deg")
TIMING_COLUMNS = ("wall_s", "worker", "folder", "plan.planning_time_s", "plan.refine_time_s", "plan.refine_build_s")
"""Columns that depend on the machine and the moment rather than the run (with ``*.solve_time_ms.*``)."""


def is_timing(column: str) -> bool:
    """Whether a column measures wall time or where a run ran (differs between identical runs)."""
    return column in TIMING_COLUMNS or ".solve_time_ms." in column


def _flat(prefix: str, d: dict, out: dict) -> None:
    for k, v in d.items():
        if isinstance(v, dict):
            _flat(f"{prefix}{k}.", v, out)
        else:
            out[prefix + k] = _scalar(v)  # a list (a run's safety stops) as its JSON text: one cell


def _scalar(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def row(record: dict) -> dict:
    """One record as a flat row."""
    out = {"run": record["index"], "key": record["key"], "status": record["status"], "seed": record["seed"]}
    for k in START:
        out[f"start.{k}"] = record["start"][k]
    for p, v in record["params"].items():
        if p != "seed":
            out[p] = _scalar(v)
    m = record.get("metrics") or {}
    if "plan" in m:
        _flat("plan.", m["plan"], out)
    for label in RUN_LABELS:
        run = m.get("runs", {}).get(label)
        if run is not None:
            _flat(f"{label}.", run, out)
            out[f"{label}.success"] = success(m, label)
    if m.get("geometry"):
        _flat("geometry.", m["geometry"], out)
    for k in ("wall_s", "worker", "folder", "error"):
        out[k] = record.get(k)
    return out


def _order(keys: list[str]) -> list[str]:
    head = [k for k in keys if not k.startswith(("plan.", "open_loop.", "closed_loop."))
            and k not in ("wall_s", "worker", "folder", "error")]
    groups = [[k for k in keys if k.startswith(g)] for g in ("plan.", "open_loop.", "closed_loop.")]
    tail = [k for k in ("wall_s", "worker", "folder", "error") if k in keys]
    return head + sum(groups, []) + tail


def rows(records: dict, runs: Iterable[Run]) -> list[dict]:
    """Rows of the runs that have a record (``records`` by key), in run order."""
    return [row(records[r.key]) for r in runs if r.key in records]


def to_table(rows_: list[dict]) -> pa.Table:
    """Rows as an Arrow table; a column missing from a row (no plan, no runs) is null there."""
    keys: dict[str, None] = {}
    for r in rows_:
        for k in r:
            keys.setdefault(k, None)
    cols = _order(list(keys))
    return pa.table({c: pa.array([r.get(c) for r in rows_]) for c in cols}) if rows_ else pa.table({})


def write(table: pa.Table, folder: Path) -> tuple[Path, Path]:
    """results.parquet and results.csv in ``folder``."""
    parquet, csv = folder / "results.parquet", folder / "results.csv"
    pq.write_table(table, parquet)
    pacsv.write_csv(table, csv)
    return parquet, csv
