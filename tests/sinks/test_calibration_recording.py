"""The calibration drive's own recording: read back through the SDK's reader, the rig's bodies per tick and each
estimate within its sigma against the simulated value."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import rerun.chunk as rc

from stack.core.records import GEOMETRY_COLUMNS
from stack.core.vehicle import VehicleParams
from stack.sinks.calibration_recording import record_calibration

RIG = dataclasses.replace(VehicleParams(), hitch_offset=1.2, trailer_wheelbase=2.72)


def _rows(path: Path, entity: str, component: str) -> tuple[np.ndarray, list]:
    times, values = [], []
    for c in rc.RrdReader(path).stream().filter(content=entity, is_static=False).to_chunks():
        if c.entity_path != entity:
            continue
        b = c.to_record_batch()
        times += [t.total_seconds() for t in b.column("sim_time").to_pylist()]
        values += b.column(component).to_pylist()
    order = np.argsort(times, kind="stable")
    return np.asarray(times)[order], [values[i] for i in order]


def test_the_recording_holds_the_bodies_per_tick_and_each_estimate_within_its_sigma(tmp_path):
    k = 50
    t = 0.1 * np.arange(k)
    x = np.column_stack((1.5 * t, np.zeros(k), np.zeros(k), np.zeros(k)))
    geometry = np.zeros((k, len(GEOMETRY_COLUMNS)))
    g = dict(zip(GEOMETRY_COLUMNS, geometry.T))
    g["hitch_offset"][:] = np.linspace(1.159, 1.19, k)
    g["hitch_offset_std"][:] = np.linspace(0.05, 0.01, k)
    g["trailer_wheelbase"][:] = 2.7
    g["hitch_bias"][:] = np.radians(0.2)
    path = tmp_path / "cal.rrd"
    record_calibration(path, t, x, geometry, RIG, np.radians(0.3), "test-calibration")
    verify = subprocess.run([str(Path(sys.executable).with_name("rerun")), "rrd", "verify", str(path)],
                            capture_output=True, text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr
    times, strips = _rows(path, "/drive/trailer", "LineStrips2D:strips")
    np.testing.assert_allclose(times, t, atol=1e-9)
    assert len(strips) == k and len(strips[0][0]) == 5  # one closed outline per tick
    times, mean = _rows(path, "/estimate/hitch_offset/estimate", "Scalars:scalars")
    _, high = _rows(path, "/estimate/hitch_offset/plus_sigma", "Scalars:scalars")
    _, true = _rows(path, "/estimate/hitch_offset/simulated", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(mean), 100.0 * g["hitch_offset"], atol=1e-9)
    np.testing.assert_allclose(np.ravel(high), 100.0 * (g["hitch_offset"] + g["hitch_offset_std"]), atol=1e-9)
    np.testing.assert_allclose(np.ravel(true), 120.0, atol=1e-9)
    _, bias = _rows(path, "/estimate/hitch_bias/simulated", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(bias), 0.3, atol=1e-9)
