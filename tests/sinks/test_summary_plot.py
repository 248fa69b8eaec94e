"""summary.png: rendered ahead in spare time or all at the end, the same picture; none after an interrupt."""

from __future__ import annotations

import dataclasses

import matplotlib.image as mpimg
import numpy as np
import pytest

from stack.sinks.summary_plot import SummarySink


def _draw(path, session, drive, spare_steps: int | None):
    """summary.png of ``session``; ``spare_steps`` idle calls after begin (None: until there is nothing left)."""
    sink = SummarySink(path, "synthetic")

    class Spare:
        """Gives the summary its spare time right after the scene, as a sink process does between messages."""

        def begin(self, context):
            n = 0
            while (spare_steps is None or n < spare_steps) and sink.idle():
                n += 1

        def step(self, record):
            pass

        def end_run(self, result, metrics):
            pass

        def close(self, metrics):
            pass

    drive([sink, Spare()], session)
    return mpimg.imread(path)


# "partly_ahead": close comes before the rendering ahead is done, so the whole figure is rendered at the end
# after a few panels were rendered for the caches; that must not change a pixel either.
@pytest.mark.parametrize("spare_steps", [None, 2], ids=["rendered_ahead", "partly_ahead"])
def test_rendering_ahead_gives_the_same_png(tmp_path, session, drive, spare_steps):
    at_once = _draw(tmp_path / "at_once.png", session, drive, spare_steps=0)
    ahead = _draw(tmp_path / "ahead.png", session, drive, spare_steps=spare_steps)
    assert at_once.shape == ahead.shape and at_once.shape[0] > 500
    assert np.array_equal(at_once, ahead)
    assert (at_once < 0.5).any()  # something was drawn


def test_rendering_ahead_with_moving_obstacles_gives_the_same_png(tmp_path, make_session, drive):
    from stack.core.geometry import box_polygon
    from stack.core.moving import MovingObstacle

    walker = MovingObstacle.build("walker", box_polygon(0.0, 0.0, 0.5, 0.5, 0.0),
                                  [(0.0, -8.0, 5.0, 0.0), (3.0, 4.0, 5.0, 0.0)])
    session = make_session(moving=(walker,))
    at_once = _draw(tmp_path / "at_once.png", session, drive, spare_steps=0)
    ahead = _draw(tmp_path / "ahead.png", session, drive, spare_steps=None)
    assert np.array_equal(at_once, ahead)


def test_rendering_ahead_without_a_plan_gives_the_same_png(tmp_path, session, drive):
    failed = dataclasses.replace(session, context=dataclasses.replace(session.context, plan=None, runs=()),
                                 records={}, results={}, metrics={"scenario": "synthetic"})
    at_once = _draw(tmp_path / "at_once.png", failed, drive, spare_steps=0)
    ahead = _draw(tmp_path / "ahead.png", failed, drive, spare_steps=None)
    assert np.array_equal(at_once, ahead)


def test_an_interrupted_run_has_no_summary(tmp_path, session, drive):
    sink = SummarySink(tmp_path / "summary.png", "synthetic")
    with pytest.raises(KeyboardInterrupt):
        drive([sink], session, stop_after=10)
    sink.close({"interrupted": True})
    assert not (tmp_path / "summary.png").exists()
