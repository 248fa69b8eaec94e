"""Plain files in a run folder: CSV tables, JSON and text."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from stack.core.kinematics import trailer_axle
from stack.core.plan import Plan
from stack.core.vehicle import VehicleParams

PLAN_COLUMNS = ("t", "x_r", "y_r", "psi1", "psi2", "x_t", "y_t", "v_r", "delta_f")
PLAN_FILE_COLUMNS = PLAN_COLUMNS + ("steer",)
"""plan.csv: ``delta_f`` is the steer command held from t_k to t_k+1, ``steer`` the actuator's angle at t_k."""


def plan_table(plan: Plan, p: VehicleParams) -> np.ndarray:
    """The plan as rows of :data:`PLAN_FILE_COLUMNS` (a search path's actuator angle is its held wheel angle)."""
    steer = plan.steer if plan.steer is not None else plan.u[:, 1]
    return np.column_stack((plan.t, plan.x, trailer_axle(plan.x, p), plan.u, steer))


def write_csv(path: Path, columns, rows: np.ndarray) -> None:
    """A CSV with a header row, full float precision."""
    with open(path, "w", encoding="utf-8") as f:
        f.write(",".join(columns) + "\n")
        np.savetxt(f, rows, delimiter=",", fmt="%.10g")


def json_ready(obj):
    """Plain JSON types for numpy values; NaN and inf (which JSON cannot hold) become null."""
    if isinstance(obj, dict):
        return {k: json_ready(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_ready(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def write_json(path: Path, obj) -> None:
    """Pretty JSON, written to a temporary name and renamed so a reader never sees half a file."""
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(json_ready(obj), indent=2) + "\n", encoding="utf-8")
    tmp.replace(path)


def write_text(path: Path, text: str) -> None:
    """A text file."""
    path.write_text(text, encoding="utf-8")
