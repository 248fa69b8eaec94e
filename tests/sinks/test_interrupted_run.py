"""A run cut short midway (an exception in the loop, as Ctrl-C would be) still leaves two valid files."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import rerun.chunk as rc
from mcap.reader import make_reader

from stack.sinks.mcap_read import UNFINISHED, read_session
from stack.sinks.mcap_sink import McapSink
from stack.sinks.rerun_sink import RerunSink

RERUN_CLI = str(Path(sys.executable).with_name("rerun"))
STOP_AFTER = 40 + 12  # all 40 open-loop ticks, then 12 of the closed-loop run


@pytest.fixture(scope="module")
def interrupted(tmp_path_factory, session, drive):
    folder = tmp_path_factory.mktemp("interrupted")
    sinks = [RerunSink(folder / "recording.rrd", "interrupted"), McapSink(folder / "recording.mcap")]
    assert len(session.records["open_loop"]) == 40
    try:
        with pytest.raises(KeyboardInterrupt):
            drive(sinks, session, stop_after=STOP_AFTER)
    finally:
        # What the CLI's finally does; a second close (a later except clause, say) must not harm the files.
        for s in sinks:
            s.close({"interrupted": True})
        for s in sinks:
            s.close({})
    # Kept alive while the tests read, so only close() can have written the .rrd footer.
    yield folder
    del sinks


def test_rrd_is_valid_with_a_footer(interrupted):
    res = subprocess.run([RERUN_CLI, "rrd", "verify", str(interrupted / "recording.rrd")], capture_output=True,
                         text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    summary = rc.RrdReader(interrupted / "recording.rrd").store().summary()
    assert "/world/closed_loop/car" in summary


def test_rrd_has_the_scalars_of_the_unfinished_run(interrupted, session):
    stream = rc.RrdReader(interrupted / "recording.rrd").stream()
    rows = sum(c.num_rows for c in stream.filter(content="/plots/tracking/closed_loop/e_ct", is_static=False)
               .to_chunks())
    assert rows == 12


def test_mcap_is_valid_and_holds_the_ticks_written(interrupted, session):
    path = interrupted / "recording.mcap"
    with open(path, "rb") as f:
        summary = make_reader(f, validate_crcs=True).get_summary()
    counts = {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    assert counts["/open_loop/state"] == 40 and counts["/closed_loop/state"] == 12
    assert counts["/closed_loop/scene"] == counts["/closed_loop/tf/trailer"] == 12
    check = subprocess.run([RERUN_CLI, "mcap", "check", str(path)], capture_output=True, text=True, timeout=120)
    assert check.returncode == 0, check.stdout + check.stderr


def test_reader_marks_the_unfinished_run(interrupted, session):
    logged = read_session(interrupted / "recording.mcap")
    runs = {r.result.run: r for r in logged.runs}
    assert runs["open_loop"].finished and runs["open_loop"].result.outcome == "time_limit"
    assert not runs["closed_loop"].finished and runs["closed_loop"].result.outcome == UNFINISHED
    np.testing.assert_array_equal(runs["closed_loop"].result.e_ct, session.results["closed_loop"].e_ct[:12])
    assert logged.metrics == {"interrupted": True}
