"""RerunSink: drive it with a synthetic session, read the .rrd back through the SDK's reader and the bundled CLI."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk as rc

from stack.core.footprint import car_polygon
from stack.core.kinematics import hitch_point, trailer_axle
from stack.sinks.rerun_sink import APPLICATION_ID, SIGNALS, RerunSink

RERUN_CLI = str(Path(sys.executable).with_name("rerun"))
PER_TICK = ("car", "trailer", "hitch", "trace")


def rerun_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([RERUN_CLI, *args], capture_output=True, text=True, timeout=120)


def chunks(path: Path, content: str, is_static: bool) -> list:
    return [c for c in rc.RrdReader(path).stream().filter(content=content, is_static=is_static).to_chunks()
            if c.entity_path == content]


def column(path: Path, entity: str, component: str, is_static: bool = False) -> tuple[np.ndarray, list]:
    """``sim_time`` [s] and the component's values of every row of ``entity``, ordered by time."""
    times, values = [], []
    for c in chunks(path, entity, is_static):
        b = c.to_record_batch()
        if component not in b.schema.names:
            continue
        if not is_static:
            times += [t.total_seconds() for t in b.column("sim_time").to_pylist()]
        values += b.column(component).to_pylist()
    order = np.argsort(times, kind="stable") if times else np.arange(len(values))
    return np.asarray(times)[order] if times else np.array([]), [values[i] for i in order]


@pytest.fixture(scope="module")
def rrd(tmp_path_factory, session, drive):
    path = tmp_path_factory.mktemp("rrd") / "recording.rrd"
    sink = RerunSink(path, "synthetic-seed3-test")
    drive([sink], session)
    # The sink stays alive while the tests read: a stream that is dropped writes its footer on its own, which
    # would hide a close() that does not.
    yield path
    del sink


def test_bundled_cli_verifies_the_file(rrd):
    res = rerun_cli("rrd", "verify", str(rrd))
    assert res.returncode == 0, res.stderr


def test_recording_and_blueprint_are_embedded(rrd):
    reader = rc.RrdReader(rrd)
    (recording,) = reader.recordings()
    assert (recording.application_id, recording.recording_id) == (APPLICATION_ID, "synthetic-seed3-test")
    (blueprint,) = reader.blueprints()
    assert blueprint.application_id == APPLICATION_ID
    views = {}
    for c in reader.stream(store=blueprint).to_chunks():
        b = c.to_record_batch()
        if "ViewBlueprint:class_identifier" in b.schema.names:
            views[b.column("ViewBlueprint:display_name").to_pylist()[0][0]] = \
                b.column("ViewBlueprint:class_identifier").to_pylist()[0][0]
    assert views == {"top-down (y up)": "2D", "tracking errors": "TimeSeries", "steering & speed": "TimeSeries",
                     "hitch angle": "TimeSeries", "solve time": "TimeSeries",
                     "geometry estimate (minus believed)": "TimeSeries"}
    # store() reads the footer's manifest: it fails on a file whose footer was never written.
    assert "/world/closed_loop/car" in reader.store().summary()


def test_scene_is_flipped_to_y_up_at_the_root_of_the_2d_view(rrd):
    _, scale = column(rrd, "/world", "Transform3D:scale", is_static=True)
    assert scale == [[[1.0, -1.0, 1.0]]]


def test_static_scene_is_logged(rrd, session):
    ctx = session.context
    for entity, component in (("/world/map/occupied", "Image:buffer"), ("/world/map/inflated", "Image:buffer"),
                              ("/world/obstacles", "LineStrips2D:strips"), ("/world/plan/car", "LineStrips2D:strips"),
                              ("/world/plan/trailer", "LineStrips2D:strips"), ("/world/goal", "Points2D:positions"),
                              ("/world/explored/free", "LineStrips2D:strips"),
                              ("/world/explored/rejected", "LineStrips2D:strips")):
        _, values = column(rrd, entity, component, is_static=True)
        assert len(values) == 1, entity
    _, rejected = column(rrd, "/world/explored/rejected", "LineStrips2D:strips", is_static=True)
    assert len(rejected[0]) == int(ctx.explored.collided.sum())
    _, obstacles = column(rrd, "/world/obstacles", "LineStrips2D:strips", is_static=True)
    assert len(obstacles[0]) == len(ctx.world.obstacles)
    _, plan = column(rrd, "/world/plan/trailer", "LineStrips2D:strips", is_static=True)
    np.testing.assert_allclose(plan[0][0], trailer_axle(ctx.plan.x, ctx.vehicle), atol=1e-5)
    # Whether the plan was refined, in words: a search path must never pass for a refined plan.
    _, status = column(rrd, "/world/plan/status", "TextDocument:text", is_static=True)
    assert str(status[0][0]) == f"plan: {ctx.plan.refinement_status}"
    assert "search path" in str(status[0][0])


def test_occupancy_image_rows_follow_the_grid(rrd, session):
    _, fmt = column(rrd, "/world/map/occupied", "Image:format", is_static=True)
    _, buf = column(rrd, "/world/map/occupied", "Image:buffer", is_static=True)
    ny, nx = session.context.grid.occupied.shape
    assert (fmt[0][0]["width"], fmt[0][0]["height"]) == (nx, ny)
    alpha = np.asarray(buf[0][0], dtype=np.uint8).reshape(ny, nx, 4)[..., 3]
    np.testing.assert_array_equal(alpha > 0, session.context.grid.occupied)


@pytest.mark.parametrize("run", ["open_loop", "closed_loop"])
def test_one_row_per_tick_for_per_tick_entities(rrd, session, run):
    t = session.results[run].t
    for name in PER_TICK:
        times, _ = column(rrd, f"/world/{run}/{name}",
                          "Points2D:positions" if name == "hitch" else "LineStrips2D:strips")
        np.testing.assert_allclose(times, t, atol=1e-9, err_msg=name)


def test_horizon_only_where_the_controller_had_one(rrd, session):
    times, horizon = column(rrd, "/world/closed_loop/horizon", "LineStrips2D:strips")
    np.testing.assert_allclose(times, session.results["closed_loop"].t, atol=1e-9)
    rec = session.records["closed_loop"][5]
    np.testing.assert_allclose(horizon[5][0], trailer_axle(rec.diagnostics.predicted, session.context.vehicle),
                               atol=1e-5)
    times, ref = column(rrd, "/world/closed_loop/reference_window", "LineStrips2D:strips")
    assert len(times) == len(session.results["closed_loop"].t)
    assert chunks(rrd, "/world/open_loop/horizon", False) == []


def test_bodies_are_the_footprint_outlines(rrd, session):
    p = session.context.vehicle
    _, cars = column(rrd, "/world/open_loop/car", "LineStrips2D:strips")
    _, hitches = column(rrd, "/world/open_loop/hitch", "Points2D:positions")
    for k in (0, 17, len(cars) - 1):
        x = session.records["open_loop"][k].x
        poly = car_polygon(x, p)
        np.testing.assert_allclose(cars[k][0], np.vstack((poly, poly[:1])), atol=1e-4)
        np.testing.assert_allclose(hitches[k][0], hitch_point(x, p), atol=1e-5)


def test_trace_segments_join_up(rrd, session):
    p = session.context.vehicle
    _, segs = column(rrd, "/world/closed_loop/trace", "LineStrips2D:strips")
    tr = trailer_axle(session.results["closed_loop"].x, p)
    for k in range(1, len(segs)):
        np.testing.assert_allclose(segs[k][0], tr[k - 1:k + 1], atol=1e-5)


@pytest.mark.parametrize("run", ["open_loop", "closed_loop"])
def test_scalar_series_equal_the_run_arrays(rrd, session, run):
    res = session.results[run]
    for panel, signal, _ in SIGNALS:
        times, values = column(rrd, f"/plots/{panel}/{run}/{signal}", "Scalars:scalars")
        np.testing.assert_allclose(times, res.t, atol=1e-9)
        got = np.array([v[0] for v in values])
        want = {"e_ct": res.e_ct, "e_yaw_deg": np.degrees(res.e_yaw), "solve_ms": res.solve_ms,
                "steer_deg": np.degrees(res.u_applied[:, 1]), "speed": res.u_applied[:, 0],
                "hitch_deg": np.degrees(np.angle(np.exp(1j * (res.x[:, 2] - res.x[:, 3]))))}[signal]
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12, err_msg=signal)


def test_close_twice_is_harmless(tmp_path, session, drive):
    path = tmp_path / "r.rrd"
    sink = RerunSink(path, "twice")
    drive([sink], session)
    sink.close({})
    assert rerun_cli("rrd", "verify", str(path)).returncode == 0


REPLAN_TICK = 9


@pytest.fixture(scope="module")
def replanned_rrd(tmp_path_factory, make_session, drive):
    """A recording whose closed-loop run replans at :data:`REPLAN_TICK`, with the session it came from."""
    session = make_session(seed=6, replan_at=REPLAN_TICK)
    path = tmp_path_factory.mktemp("rrd_replan") / "recording.rrd"
    sink = RerunSink(path, "synthetic-replan-test", batch_ticks=4)  # the replan falls inside a batch
    drive([sink], session)
    yield path, session, session.records["closed_loop"][REPLAN_TICK]
    del sink


def test_a_replan_is_drawn_from_the_tick_that_adopted_it(replanned_rrd):
    path, session, rec = replanned_rrd
    assert rec.replan is not None
    assert rerun_cli("rrd", "verify", str(path)).returncode == 0
    times, strips = column(path, "/world/closed_loop/replan", "LineStrips2D:strips")
    np.testing.assert_allclose(times, [rec.t], atol=1e-9)
    (strip,) = strips[0]
    np.testing.assert_allclose(strip, trailer_axle(rec.replan.x, session.context.vehicle), atol=1e-5)
    _, colours = column(path, "/world/closed_loop/replan", "LineStrips2D:colors", is_static=True)
    assert len(colours) == 1
    assert chunks(path, "/world/open_loop/replan", False) == []
    # The per-tick geometry around it is unaffected.
    car_times, _ = column(path, "/world/closed_loop/car", "LineStrips2D:strips")
    np.testing.assert_allclose(car_times, session.results["closed_loop"].t, atol=1e-9)


def test_a_replan_marks_the_tracking_panel(replanned_rrd):
    path, _, rec = replanned_rrd
    times, values = column(path, "/plots/tracking/closed_loop/replan", "Scalars:scalars")
    np.testing.assert_allclose(times, [rec.t], atol=1e-9)
    assert values == [[pytest.approx(rec.e_ct, rel=1e-12)]]
    _, names = column(path, "/plots/tracking/closed_loop/replan", "SeriesPoints:names", is_static=True)
    assert names == [["closed_loop replan"]]


def test_moving_obstacles_are_animated_on_sim_time_and_hold_their_last_pose(tmp_path, make_session, drive):
    from stack.core.geometry import box_polygon
    from stack.core.moving import MovingObstacle

    walker = MovingObstacle.build("walker", box_polygon(0.0, 0.0, 0.5, 0.5, 0.0),
                                  [(0.0, -8.0, 5.0, 0.0), (3.0, 4.0, 5.0, 0.0)])
    path = tmp_path / "recording.rrd"
    sink = RerunSink(path, "moving-test")
    drive([sink], make_session(moving=(walker,)))
    times, strips = column(path, "/world/moving/walker", "LineStrips2D:strips")
    np.testing.assert_allclose(times, np.arange(31) * 0.1, atol=1e-9)  # every period up to the last row
    for t, (strip,) in zip(times, strips):
        np.testing.assert_allclose(np.asarray(strip)[:4], walker.polygon_at(t), atol=1e-5)
    del sink


def test_a_safety_stop_is_marked_where_the_trailer_was_and_logged_with_its_reason(tmp_path, session, drive):
    import dataclasses

    from stack.core.records import Stop

    k, records = 9, session.records["closed_loop"]
    stop = Stop(float(records[k].t), 0.012, 0.4, "the trailer would come 0.012 m from map.obstacles[0] within 0.40 m")
    stopped = dataclasses.replace(session, records={**session.records, "closed_loop": [
        dataclasses.replace(r, stop=stop if i == k else None) for i, r in enumerate(records)]})
    path = tmp_path / "recording.rrd"
    sink = RerunSink(path, "synthetic-stop-test", batch_ticks=4)
    drive([sink], stopped)
    assert rerun_cli("rrd", "verify", str(path)).returncode == 0
    times, positions = column(path, "/world/closed_loop/safety_stop", "Points2D:positions")
    np.testing.assert_allclose(times, [stop.t], atol=1e-9)
    np.testing.assert_allclose(positions[0][0], trailer_axle(records[k].x, session.context.rig), atol=1e-5)
    _, labels = column(path, "/world/closed_loop/safety_stop", "Points2D:labels")
    assert stop.reason in labels[0][0]
    _, lines = column(path, "/safety/closed_loop", "TextLog:text")
    assert lines == [[f"safety stop at {stop.t:.1f} s: {stop.reason}"]]
    assert chunks(path, "/world/open_loop/safety_stop", False) == []


def test_the_geometry_estimate_is_plotted_against_the_believed_rig_within_its_sigma(tmp_path, session, drive):
    import dataclasses

    from stack.core.records import GEOMETRY_COLUMNS

    result = session.results["closed_loop"]
    n, b = len(result.t), session.context.vehicle
    geometry = np.full((n, len(GEOMETRY_COLUMNS)), np.nan)
    geometry[2:] = [b.hitch_offset + 0.03, b.trailer_wheelbase + 0.01, np.radians(0.2), 0.04, 0.04, 0.003, 0.05]
    estimated = dataclasses.replace(session, results={**session.results,
                                                      "closed_loop": dataclasses.replace(result, geometry=geometry)})
    path = tmp_path / "recording.rrd"
    drive([RerunSink(path, "synthetic-geometry-test", batch_ticks=4)], estimated)
    assert rerun_cli("rrd", "verify", str(path)).returncode == 0
    times, axle = column(path, "/plots/geometry/closed_loop/axle_distance_cm", "Scalars:scalars")
    np.testing.assert_allclose(times, result.t[2:], atol=1e-9)
    np.testing.assert_allclose(np.ravel(axle), 4.0, atol=1e-9)
    _, high = column(path, "/plots/geometry/closed_loop/axle_distance_high_cm", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(high), 9.0, atol=1e-9)
    _, bias = column(path, "/plots/geometry/closed_loop/hitch_bias_deg", "Scalars:scalars")
    np.testing.assert_allclose(np.ravel(bias), 0.2, atol=1e-9)
    assert chunks(path, "/plots/geometry/open_loop/axle_distance_cm", False) == []
