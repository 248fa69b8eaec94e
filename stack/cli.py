"""``stack-run SCENARIO``: plan one scenario, replay and track it, and write its run folder.

The only place that knows about folders, printing and exit codes. Exit codes: 0 completed, 2 invalid
input, 3 no plan found, 4 a closed-loop run ended in collision, jackknife or controller failure (with --strict), 130
interrupted (Ctrl-C or SIGTERM).
"""

from __future__ import annotations

import argparse
import datetime as _dt
import signal
import sys
import time
from pathlib import Path

from stack.console import EXIT_INTERRUPTED, ArgumentError, Parser, run_command
from stack.run_folder import new_run_folder, run_into_folder
from stack.scenario import ScenarioError, load

EXIT_OK, EXIT_NO_PLAN, EXIT_UNSAFE = 0, 3, 4


def _parser() -> argparse.ArgumentParser:
    ap = Parser(prog="stack-run", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario YAML file (format v1, see docs/scenarios.md)")
    ap.add_argument("--out", metavar="DIR", help="run folder (default logs/<name>/<timestamp>/); must be new or empty")
    ap.add_argument("--seed", type=int, default=0, help="disturbance seed (default 0)")
    ap.add_argument("--strict", action="store_true",
                    help="exit 4 when the closed loop collides, jackknifes or its controller gives up")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    return ap


def _make_folder(out: str | None, name: str) -> Path:
    if out:
        folder = Path(out)
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise ArgumentError(f"--out {folder}: exists and is not an empty folder; choose a new one")
        folder.mkdir(parents=True, exist_ok=True)
        return folder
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
    print(f"{'':28s}" + "".join(f"{lab:>16s}" for lab in labels))
    for title, key, fmt in rows:
        print(f"{title:28s}" + "".join(f"{fmt.format(runs[lab].get(key, '-')):>16s}" for lab in labels))
    cl = runs.get("closed_loop")
    if cl and cl.get("solve_time_ms"):
        st = cl["solve_time_ms"]
        print(f"{'NMPC solve [ms] med/p95/max':28s}{'':>16s}{st['median']:.1f}/{st['p95']:.1f}/{st['max']:.1f}"
              f"  failures {cl['solver_failures']}")


def run(args, interrupt: "_Interrupt") -> int:
    """Everything after argument parsing; returns the exit code."""
    started = time.perf_counter()
    sc = load(args.scenario)
    folder = _make_folder(args.out, sc.name)
    print(f"run folder: {folder}")
    out = run_into_folder(folder, sc, args.seed, progress=lambda s: print(f"  {s} ...", flush=True), stop=interrupt)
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
    return EXIT_OK


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    interrupt = _Interrupt()
    signal.signal(signal.SIGTERM, interrupt.handle)
    signal.signal(signal.SIGINT, interrupt.handle)
    return run_command(argv, lambda: run(_parser().parse_args(argv), interrupt), (ScenarioError,))


if __name__ == "__main__":
    sys.exit(main())
