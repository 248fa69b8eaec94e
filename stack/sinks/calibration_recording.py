"""A calibration drive as a Rerun recording of its own: the rig from above on ``sim_time``, and the estimate of each
length and of the hitch sensor's bias within one sigma against the simulated values.

The drive has no map and no plan, so it is not a run of :class:`stack.sinks.rerun_sink.RerunSink`; it uses that
sink's application id, timeline and body outlines, so the two read alike in one viewer.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import rerun as rr
import rerun.blueprint as rrb

from stack.core.footprint import car_polygon, trailer_polygon
from stack.core.kinematics import trailer_axle
from stack.core.records import GEOMETRY_COLUMNS
from stack.core.vehicle import VehicleParams
from stack.sinks.rerun_sink import APPLICATION_ID, TIMELINE

ESTIMATES = (("hitch_offset", "hitch_offset_std", "hitch offset L_H [cm]", 100.0),
             ("trailer_wheelbase", "trailer_wheelbase_std", "trailer wheelbase L_T [cm]", 100.0),
             ("hitch_bias", "hitch_bias_std", "hitch sensor bias [deg]", float(np.degrees(1.0))))
"""Per estimate panel: its column, its sigma's column, its title, and its scale from SI."""


def _blueprint() -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Horizontal(
        rrb.Spatial2DView(origin="/drive", name="calibration drive"),
        rrb.Vertical(*(rrb.TimeSeriesView(origin=f"/estimate/{key}", name=title) for key, _, title, _ in ESTIMATES)),
        column_shares=[1.2, 1.0]))


def record_calibration(path: Path, t: np.ndarray, x: np.ndarray, geometry: np.ndarray, simulated: VehicleParams,
                       hitch_bias: float, recording_id: str) -> None:
    """Write the drive (``t[K]``, true states ``x[K, 4]`` of the ``simulated`` rig, the estimate per tick
    ``geometry[K, 7]`` in :data:`GEOMETRY_COLUMNS`, the simulated sensor's ``hitch_bias`` [rad]) to ``path``."""
    rec = rr.RecordingStream(APPLICATION_ID, recording_id=recording_id)
    rec.set_log_time_enabled(False)
    rec.save(Path(path), default_blueprint=_blueprint())
    try:
        index = [rr.TimeColumn(TIMELINE, duration=np.asarray(t, dtype=float))]
        for name, polygon, colour in (("car", car_polygon, (70, 130, 220)), ("trailer", trailer_polygon,
                                                                             (60, 170, 90))):
            outline = polygon(x, simulated)
            rec.log(f"/drive/{name}", rr.LineStrips2D.from_fields(colors=[colour], radii=[0.04]), static=True)
            rec.send_columns(f"/drive/{name}", indexes=index, columns=rr.LineStrips2D.columns(
                strips=np.concatenate((outline, outline[:, :1]), axis=1)))
        rec.log("/drive/paths/car", rr.LineStrips2D([x[:, :2]], colors=[(70, 130, 220, 120)], radii=[0.02]),
                static=True)
        rec.log("/drive/paths/trailer", rr.LineStrips2D([trailer_axle(x, simulated)], colors=[(60, 170, 90, 120)],
                                                        radii=[0.02]), static=True)
        g = dict(zip(GEOMETRY_COLUMNS, np.asarray(geometry, dtype=float).T))
        true = {"hitch_offset": simulated.hitch_offset, "trailer_wheelbase": simulated.trailer_wheelbase,
                "hitch_bias": hitch_bias}
        for key, std, _, scale in ESTIMATES:
            mean, sd = g[key] * scale, g[std] * scale
            for signal, values, colour, width in (("estimate", mean, (70, 130, 220), 2.0),
                                                  ("minus_sigma", mean - sd, (150, 180, 235), 1.0),
                                                  ("plus_sigma", mean + sd, (150, 180, 235), 1.0),
                                                  ("simulated", np.full(len(t), true[key] * scale), (220, 60, 50),
                                                   1.5)):
                entity = f"/estimate/{key}/{signal}"
                rec.log(entity, rr.SeriesLines(names=[signal.replace("_", " ")], colors=[colour], widths=[width]),
                        static=True)
                rec.send_columns(entity, indexes=index, columns=rr.Scalars.columns(scalars=values))
        rec.flush(timeout_sec=30.0)
    finally:
        rec.disconnect()  # writes the file's footer
