"""``stack-run --view / --serve / --foxglove``: live viewers of a short run, with no GUI and no display.

One run where the Rerun viewers fail (no display, a taken port): one line each on stderr, exit 0, whole files, and
no wait after it without a terminal. One run
serving both ways: a Rerun client fetches the run from the printed web viewer's gRPC server after the run (while
``--linger`` keeps it up), a Foxglove WebSocket client receives its messages, and Ctrl-C ends the wait with the
run's exit code.
"""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

from mcap.reader import make_reader

from stack.sinks.rerun_viewer import free_port, rerun_binary

ROOT = Path(__file__).resolve().parent.parent
MINIMAL = ROOT / "tests" / "data" / "minimal.yaml"


def short_scenario(tmp_path: Path, seconds: float = 2.0) -> Path:
    """The minimal scenario cut to ``seconds`` of simulated time per run (10 ticks a second): enough to stream, quick
    to run."""
    path = tmp_path / "short.yaml"
    path.write_text(MINIMAL.read_text(encoding="utf-8") + f"sim: {{time_limit: {seconds}}}\n", encoding="utf-8")
    return path


def headless_env() -> dict:
    env = {k: v for k, v in os.environ.items() if k not in ("DISPLAY", "WAYLAND_DISPLAY")}
    env["PYTHONPATH"] = str(ROOT) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def rerun_cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([str(rerun_binary()), *args], capture_output=True, text=True, timeout=120)


def assert_whole_files(out: Path) -> None:
    res = rerun_cli("rrd", "verify", str(out / "recording.rrd"))
    assert res.returncode == 0, res.stderr
    res = rerun_cli("mcap", "check", str(out / "recording.mcap"))
    assert res.returncode == 0, res.stderr
    assert json.loads((out / "metrics.json").read_text())["runs"]["closed_loop"]["ticks"] > 0


def test_viewers_that_cannot_start_are_one_line_each_and_the_run_completes(tmp_path):
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        out = tmp_path / "run"
        proc = subprocess.run([sys.executable, "-m", "stack.cli", str(short_scenario(tmp_path)), "--out", str(out),
                               "--view", str(free_port()), "--serve", str(port), "--foxglove", "0"],
                              cwd=ROOT, env=headless_env(), capture_output=True, text=True, timeout=600,
                              stdin=subprocess.DEVNULL)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stderr.splitlines()
    assert [ln.split(":")[0] for ln in lines] == ["--view", "--serve"], proc.stderr
    assert "no display" in lines[0] and f"127.0.0.1:{port} is taken" in lines[1]
    # The Foxglove server did start; stdin is not a terminal and there is no --linger, so no wait after the run.
    assert "Foxglove: open connection ws://127.0.0.1:" in proc.stdout and "serving the run" not in proc.stdout
    assert_whole_files(out)


def read_until(proc: subprocess.Popen, prefix: str, seen: list[str], timeout: float = 300.0) -> str:
    """Lines of stack-run's stdout into ``seen`` until one starts with ``prefix``; that line."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        line = proc.stdout.readline()
        if not line:
            raise AssertionError(f"stack-run ended before {prefix!r}: {''.join(seen)}{proc.stderr.read()}")
        seen.append(line)
        if line.startswith(prefix):
            return line.strip()
    raise AssertionError(f"no {prefix!r} within {timeout} s")


def test_serve_and_foxglove_stream_the_run_and_stay_up_while_it_lingers(tmp_path, foxglove_client, rrd_rows):
    out, web_port = tmp_path / "run", free_port()
    # 8 s (80 ticks): long enough for a subscription that lands after the closed loop's first tick, under load, to
    # see more of it than its last message (a 2 s run was outpaced in a fresh clone's CI: one tick arrived).
    proc = subprocess.Popen([sys.executable, "-m", "stack.cli", str(short_scenario(tmp_path, 8.0)), "--out", str(out),
                             "--serve", str(web_port), "--foxglove", "0", "--linger", "120"],
                            cwd=ROOT, env=headless_env(), stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    seen: list[str] = []
    client = received = None
    try:
        page = read_until(proc, "Rerun web viewer: open ", seen).split()[-1]
        ws_url = read_until(proc, "Foxglove: open connection ", seen).split()[3]
        client = foxglove_client(ws_url)  # connects while the run plans
        read_until(proc, "serving the run for 120 s more", seen)

        # The run is over and its files closed; the web viewer's server still holds the whole recording.
        with urllib.request.urlopen(page, timeout=30) as r:
            assert r.status == 200 and b"<html" in r.read(2000).lower()
        grpc = urllib.parse.parse_qs(urllib.parse.urlparse(page).query)["url"][0]
        assert grpc.startswith("rerun+http://127.0.0.1:") and grpc.endswith("/proxy")
        own, own_ids = rrd_rows(out / "recording.rrd")
        received = tmp_path / "received.rrd"
        fetch = subprocess.Popen([str(rerun_binary()), grpc, "--save", str(received), "--bind", "127.0.0.1",
                                  "--port", str(free_port())], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        try:
            deadline = time.monotonic() + 60
            while not (received.exists() and received.stat().st_size and rrd_rows(received)[0] == own):
                assert time.monotonic() < deadline, "the served recording never arrived whole"
                time.sleep(0.2)
        finally:
            fetch.terminate()
            fetch.wait(30)
        assert rrd_rows(received)[1] == own_ids  # the recording with its blueprint

        proc.send_signal(signal.SIGINT)  # Ctrl-C ends the wait, not the (finished) run
        rest, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        if client is not None:
            client.stop()
    assert proc.returncode == 0, err
    assert err == "", err

    with open(out / "recording.mcap", "rb") as f:
        reader = make_reader(f, validate_crcs=True)
        mcap_topics = {c.topic for c in reader.get_summary().channels.values()}
        last = {}
        for _, channel, message in reader.iter_messages():
            last[channel.topic] = (message.log_time, bytes(message.data))
    got = client.received
    assert set(got) == mcap_topics  # the same channels
    assert all(got[topic][-1] == last[topic] for topic in mcap_topics)  # up to each one's last message
    # It watched the run, not only the latched end: more than the one message a late subscriber is sent. How many
    # depends on how soon its subscription lands (the channel is advertised at the closed loop's first tick, and
    # a 2 s run's 20 ticks outpaced it under load: 7 of them arrived once, and once only the last).
    # (A subscriber may get a channel's latest message twice: once live, once latched.)
    times = [t for t, _ in got["/closed_loop/state"]]
    assert len(set(times)) >= 2 and times == sorted(times), (len(times), sorted(set(times))[:3])
    assert_whole_files(out)
