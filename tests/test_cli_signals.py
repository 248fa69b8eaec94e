"""stack-run killed midway (SIGINT, SIGTERM) exits 130 and leaves every file valid with what was done."""

from __future__ import annotations

import csv
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from mcap.reader import make_reader

ROOT = Path(__file__).resolve().parents[1]
RERUN_CLI = str(Path(sys.executable).with_name("rerun"))


def _start(out: Path) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "stack.cli", str(ROOT / "scenarios/parallel.yaml"), "--out",
                             str(out)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _wait_for_closed_loop(proc: subprocess.Popen, out: Path, rows: int = 20, timeout: float = 120.0) -> None:
    """Until the closed-loop CSV has ``rows`` rows: the run is then surely in the middle of its work."""
    end = time.monotonic() + timeout
    path = out / "closed_loop.csv"
    while time.monotonic() < end:
        if proc.poll() is not None:
            pytest.fail(f"stack-run ended before it could be interrupted: {proc.stderr.read()}")
        if path.exists() and path.read_text().count("\n") > rows:
            return
        time.sleep(0.05)
    proc.kill()
    pytest.fail("stack-run never reached the closed-loop run")


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_interrupted_run_leaves_valid_files(tmp_path, sig):
    # The closed loop runs for about a second after its 20th row; on a loaded machine this process can be
    # descheduled that long, and the sink process writes the rows a little after the ticks. The run may then end
    # before the signal lands (its files are complete, metrics.json says nothing of an interrupt), and the
    # attempt is made again.
    for attempt in range(3):
        out = tmp_path / f"run{attempt}"
        proc = _start(out)
        _wait_for_closed_loop(proc, out)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=120)
        metrics = json.loads((out / "metrics.json").read_text())
        if proc.returncode != 0 and metrics.get("interrupted"):
            break
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err

    assert metrics["interrupted"] is True and metrics["plan"]["found"] is True
    assert metrics["runs"]["open_loop"]["ticks"] > 0

    with open(out / "closed_loop.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) >= 20 and all(len(r) == len(rows[0]) and None not in r.values() for r in rows)

    verify = subprocess.run([RERUN_CLI, "rrd", "verify", str(out / "recording.rrd")], capture_output=True,
                            text=True, timeout=120)
    assert verify.returncode == 0, verify.stderr
    with open(out / "recording.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        summary = reader.get_summary()
        assert sum(1 for _ in reader.iter_messages()) > 0
    counts = {c.topic: summary.statistics.channel_message_counts[i] for i, c in summary.channels.items()}
    assert counts["/closed_loop/state"] >= 20
