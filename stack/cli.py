"""``stack-run SCENARIO``: plan one scenario, replay and track it, and write its run folder.

Live viewing, besides the files: ``--view`` streams the run into the native Rerun viewer, ``--serve`` serves the
Rerun web viewer and prints its URL, ``--foxglove`` serves the MCAP's channels over Foxglove's WebSocket. A viewer
that cannot start, a port that is taken or a viewer closed during the run is one line on stderr; the run goes on.
The web viewer and the Foxglove server hold the run only while stack-run runs, so after a completed run it keeps
them up until Ctrl-C when stdin is a terminal (a person is watching), otherwise not at all, or ``--linger``
seconds; the exit code is the run's either way. The native viewer is a process of its own and stays open.

The only place that knows about folders, printing and exit codes. Exit codes: 0 completed, 2 invalid
input, 3 no plan found, 4 a closed-loop run ended in collision, jackknife or controller failure (with --strict), 6
the safety layer stopped the closed loop and no plan went on from there (``stopped_safe``, with --strict), 130
interrupted (Ctrl-C or SIGTERM).
"""

from __future__ import annotations

import argparse
import contextlib
import datetime as _dt
import os
import signal
import sys
import time
from pathlib import Path

# Rerun's native logger reads RUST_LOG once, when rerun is first imported (here or in the sink process, which
# inherits it). A live viewer that goes away is reported in one line of ours; without this its gRPC client adds
# lines of retries.
os.environ.setdefault("RUST_LOG", "warn,re_grpc_client=off,re_sdk::recording_stream=off")

# Only light modules at the top: the sink process is started before the run's own imports (1.3 s) and its
# (rerun, matplotlib: 1.3 s more) overlap them on the second core. The heavy ones are imported in `run`.
from stack.console import EXIT_INTERRUPTED, ArgumentError, Parser, run_command  # noqa: E402
from stack.core.errors import ScenarioError  # noqa: E402
from stack.sinks.live_base import (DEFAULT_FOXGLOVE_PORT, DEFAULT_SERVE_PORT, DEFAULT_VIEW_PORT,  # noqa: E402
                                   LiveConfig)
from stack.sinks.sink_process import FOLDER_SINKS, SinkProcess  # noqa: E402

EXIT_OK, EXIT_NO_PLAN, EXIT_UNSAFE, EXIT_STOPPED_SAFE = 0, 3, 4, 6


def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog="stack-run", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario YAML file (format v1, see docs/scenarios.md)")
    ap.add_argument("--out", metavar="DIR", help="run folder (default logs/<name>/<timestamp>/); must be new or empty")
    ap.add_argument("--seed", type=int, default=0, help="disturbance seed (default 0)")
    ap.add_argument("--strict", action="store_true",
                    help="exit 4 when the closed loop collides, jackknifes or its controller gives up, 6 when the "
                         "safety layer stopped it for good (stopped_safe)")
    ap.add_argument("--calibration", metavar="FILE",
                    help="start the tracker's geometry estimate from a stack-calibrate file (the plan keeps the "
                         "scenario's vehicle)")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    live = ap.add_argument_group("live viewing (the run's files are written as always; all on 127.0.0.1)")
    live.add_argument("--view", nargs="?", const=DEFAULT_VIEW_PORT, type=_port(1), metavar="PORT",
                      help=f"stream the run into the native Rerun viewer on PORT (default {DEFAULT_VIEW_PORT}): "
                           "the one listening there, or a new one")
    live.add_argument("--serve", nargs="?", const=DEFAULT_SERVE_PORT, type=_port(1), metavar="PORT",
                      help=f"serve the Rerun web viewer on PORT (default {DEFAULT_SERVE_PORT}) and print the URL "
                           "to open")
    live.add_argument("--foxglove", nargs="?", const=DEFAULT_FOXGLOVE_PORT, type=_port(0), metavar="PORT",
                      help=f"start a Foxglove WebSocket server on PORT (default {DEFAULT_FOXGLOVE_PORT}, 0 any free "
                           "one) with the channels of recording.mcap")
    live.add_argument("--linger", type=_seconds, metavar="SECONDS",
                      help="after the run, keep --serve and --foxglove up this long (default: until Ctrl-C when "
                           "stdin is a terminal, else not at all)")
    return ap


def _port(lowest: int):
    """An argparse type: a TCP port from ``lowest`` to 65535."""
    def port(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = -1
        if not lowest <= value <= 65535:
            raise argparse.ArgumentTypeError(f"{text!r} is not a port ({lowest}-65535); to use the default port, "
                                             "put the flag after the scenario file")
        return value
    return port


def _seconds(text: str) -> float:
    """An argparse type: a non-negative number of seconds."""
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0.0 <= value < float("inf"):
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds (0 or more)")
    return value


def _make_folder(out: str | None, name: str) -> Path:
    if out:
        folder = Path(out)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise ArgumentError(f"--out {folder}: exists and is not an empty folder; choose a new one")
        folder.mkdir(parents=True, exist_ok=True)
        return folder
    from stack.run_folder import new_run_folder
    return new_run_folder(Path("logs"), name, _dt.datetime.now())


class _Interrupt:
    """Ctrl-C and SIGTERM: a flag the tick loop polls, so every sink sees whole ticks only.

    Until the loop has polled once (planning, set-up) there is no poller, so the signal raises
    KeyboardInterrupt there instead.
    """

    def __init__(self):
        self.requested = False
        self.polled = False

    def __call__(self) -> bool:
        self.polled = True
        return self.requested

    def handle(self, signum, frame):
        self.requested = True
        if not self.polled:
            raise KeyboardInterrupt


def _cell(fmt: str, value) -> str:
    """One value of the run table; '-' where a run does not have it."""
    return "-" if value is None else fmt.format(value)


def _print_runs(metrics: dict) -> None:
    runs = metrics.get("runs", {})
    if not runs:
        return
    rows = [("outcome", "outcome", "{}"), ("cross-track RMS [m]", "rms_cross_track_m", "{:.3f}"),
            ("cross-track max [m]", "max_cross_track_m", "{:.3f}"), ("yaw RMS [deg]", "rms_yaw_error_deg", "{:.2f}"),
            ("final position error [m]", "final_position_error_m", "{:.3f}"),
            ("final yaw error [deg]", "final_yaw_error_deg", "{:.2f}"), ("final hitch [deg]", "final_hitch_deg", "{:.1f}"),
            ("min clearance [m]", "min_clearance_m", "{:.3f}"), ("collision", "collision", "{}"),
            ("jackknife", "jackknife", "{}"), ("duration [s]", "duration_s", "{:.1f}")]
    labels = list(runs)
    if any("hit" in runs[lab] for lab in labels):
        rows.insert(1, ("hit", "hit", "{}"))
    if any("min_moving_distance_m" in runs[lab] for lab in labels):
        rows += [("closest moving obstacle [m]", "min_moving_distance_m", "{:.3f}"),
                 ("waited for them [s]", "moving_wait_s", "{:.1f}")]
    print(f"{'':28s}" + "".join(f"{lab:>16s}" for lab in labels))
    for title, key, fmt in rows:
        print(f"{title:28s}" + "".join(f"{_cell(fmt, runs[lab].get(key)):>16s}" for lab in labels))
    if any("safety_stops" in runs[lab] for lab in labels):
        print(f"{'safety stops':28s}" + "".join(f"{_cell('{}', runs[lab].get('safety_stops')):>16s}" for lab in labels))
    cl = runs.get("closed_loop")
    for lab in labels:
        for stop in runs[lab].get("stops", ()):
            print(f"  {lab} safety stop at {stop['t_s']:.1f} s: {stop['reason']}")
        if runs[lab].get("stopped_reason"):
            print(f"  {lab} stopped safe: {runs[lab]['stopped_reason']}")
    if cl and cl.get("solve_time_ms"):
        st = cl["solve_time_ms"]
        print(f"{'NMPC solve [ms] med/p95/max':28s}{'':>16s}{st['median']:.1f}/{st['p95']:.1f}/{st['max']:.1f}"
              f"  failures {cl['solver_failures']}")
    geometry = metrics.get("geometry")
    if geometry:
        e, sd, b, sim = (geometry[k] for k in ("estimated", "sigma", "believed", "simulated"))
        print(f"geometry estimate: L_H + L_T {e['axle_distance_m']:.3f} +- {sd['axle_distance_m']:.3f} m (believed "
              f"{b['axle_distance_m']:.3f}, simulated {sim['axle_distance_m']:.3f}), hitch sensor bias "
              f"{e['hitch_bias_deg']:.2f} +- {sd['hitch_bias_deg']:.2f} deg (simulated {sim['hitch_bias_deg']:.2f})")


def run(args, interrupt: "_Interrupt") -> int:
    """Everything after argument parsing; returns the exit code."""
    started = time.perf_counter()
    config = LiveConfig(view_port=args.view, serve_port=args.serve, foxglove_port=args.foxglove)
    with contextlib.ExitStack() as scope:
        # Live viewers' servers live in this process, and so must the sinks that feed them.
        sink_process = None if config.enabled else _start_sink_process(scope)
        from stack.run_folder import run_into_folder
        from stack.scenario import load
        sc = load(args.scenario)
        if args.calibration:
            from stack import calibrate
            sc = calibrate.with_calibration(sc, calibrate.read(args.calibration))
        folder = _make_folder(args.out, sc.name)
        print(f"run folder: {folder}")
        live = None
        if config.enabled:
            from stack.sinks.live import LiveSession
            live = scope.enter_context(LiveSession(config, notice=lambda line: print(line, file=sys.stderr,
                                                                                      flush=True)))
            for line in live.addresses:
                print(line, flush=True)
        out = run_into_folder(folder, sc, args.seed, progress=lambda s: print(f"  {s} ...", flush=True),
                              stop=interrupt, live=live, sink_process=sink_process, background_compile=True)
        code = _report(out, args, interrupt, folder, started)
        if live is not None and live.serving and code != EXIT_INTERRUPTED:
            _linger(args.linger, interrupt)
    return code


def _start_sink_process(scope: contextlib.ExitStack) -> SinkProcess | None:
    """The sink process, or None (one line on stderr) when none can be started: the sinks then run here."""
    try:
        return scope.enter_context(SinkProcess(FOLDER_SINKS))
    except OSError as e:
        print(f"note: no sink process ({e}); writing the files from the run itself", file=sys.stderr, flush=True)
        return None


def _report(out, args, interrupt: "_Interrupt", folder: Path, started: float) -> int:
    """Print how the run went; its exit code."""
    if out is None or out.interrupted:
        print("interrupted; partial results kept", file=sys.stderr)
        return EXIT_INTERRUPTED
    metrics = out.metrics
    if interrupt.requested:  # arrived after the last tick: everything is written, but say it was cut
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    pm = metrics["plan"]
    if not pm["found"]:
        print(f"no plan: {pm['reason']} ({pm['expansions']} expansions, {pm['planning_time_s']:.2f} s)",
              file=sys.stderr)
        return EXIT_NO_PLAN
    gears = pm.get("gear_changes", 0)
    gear_note = f", {gears} change{'s' if gears != 1 else ''} of gear" if gears else ""
    print(f"plan: {pm['algorithm']}, {pm['planning_time_s']:.2f} s, {pm['expansions']} expansions, "
          f"{pm['length_m']:.1f} m{gear_note}, goal error {pm['goal_position_error_m']:.3f} m / "
          f"{pm['goal_yaw_error_deg']:.2f} deg, min clearance {pm['min_clearance_m']:.2f} m, "
          f"max |hitch| {pm['max_abs_hitch_deg']:.1f} deg")
    if pm.get("refined"):
        print(f"refined in {pm['refine_time_s']:.2f} s ({pm['refine_iterations']} iterations): max steer rate "
              f"{pm['max_steer_rate_deg_s']:.1f} deg/s")
    elif pm.get("refine_reason") != "not asked for":
        print(f"not refined ({pm.get('refine_reason')}): the search path is the plan, with its steering jumps")
    _print_runs(metrics)
    print(f"done in {time.perf_counter() - started:.1f} s: {folder}")
    cl = metrics["runs"].get("closed_loop", {})
    if args.strict and (cl.get("collision") or cl.get("jackknife") or cl.get("outcome") == "controller_failure"):
        return EXIT_UNSAFE
    if args.strict and cl.get("outcome") == "stopped_safe":
        return EXIT_STOPPED_SAFE
    return EXIT_OK


def _linger(seconds: float | None, interrupt: "_Interrupt") -> None:
    """Keep the live servers up after the run: ``seconds``, or until Ctrl-C when stdin is a terminal.

    Ctrl-C (or SIGTERM) here only ends the wait: the run was complete, its exit code stands.
    """
    if seconds is None:
        if sys.stdin is None or not sys.stdin.isatty():
            return
        print("serving the run until Ctrl-C", flush=True)
        deadline = float("inf")
    else:
        print(f"serving the run for {seconds:g} s more (Ctrl-C ends it sooner)", flush=True)
        deadline = time.monotonic() + seconds
    while not interrupt() and time.monotonic() < deadline:  # calling it marks the signal as polled
        time.sleep(0.1)


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    interrupt = _Interrupt()
    signal.signal(signal.SIGTERM, interrupt.handle)
    signal.signal(signal.SIGINT, interrupt.handle)
    return run_command(argv, lambda: run(_parser().parse_args(argv), interrupt), (ScenarioError,))


def console_main() -> None:
    """The ``stack-run`` command: :func:`main`, then the process ends without the interpreter's teardown.

    By the time ``main`` returns every file is closed and the sink process has ended; what is left is freeing
    numba's, CasADi's and OMPL's objects one by one, 0.25-0.3 s of every run (measured), which nobody waits for
    on purpose. An exception still takes the ordinary way out, with its traceback.
    """
    code = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(code)


if __name__ == "__main__":
    console_main()
