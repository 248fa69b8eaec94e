"""``stack-warm [SCENARIO ...]``: compile once, ahead of the first run, what runs of these scenarios need.

A run's inner loops are compiled on first use: numba's kernels (some 13 s on this machine, cached beside the
package) and CasADi's generated code (the search kernels, the refinement and the tracker, some 35 s more, cached in
:func:`stack.optim.compiled.default_directory`). ``stack-run`` never waits for the second (it runs interpreted while
a detached process compiles), but it cannot run numba's kernels uncompiled at a useful speed. ``make install`` runs
this on ``scenarios/parallel.yaml``, so that the Quickstart's first ``stack-run`` is as fast as every later one.
Each scenario is run once, writing nothing; CasADi's compiles go on beside numba's on a second core.

Exit codes: 0 compiled (or found compiled), 2 a scenario could not be read, 3 a compile was still under way at the
timeout.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from stack.optim.compiled import CodeCache
from stack.pipeline import run_scenario
from stack.scenario import ScenarioError, load

DEFAULT_SCENARIOS = ("scenarios/parallel.yaml",)


def warm(paths: list[Path], notice=lambda s: None, timeout: float = 900.0) -> bool:
    """Run each scenario once (no sinks) with compiles in the background, then wait for them; False when one was
    still under way after ``timeout`` [s]."""
    for path in paths:
        notice(f"warming {path}")
        run_scenario(load(path), 0, [], progress=lambda s: notice(f"  {s}"), background_compile=True)
    return CodeCache.default().wait_for_background(timeout)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="stack-warm", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenarios", nargs="*", type=Path, help=f"scenario files (default: {' '.join(DEFAULT_SCENARIOS)})")
    ap.add_argument("--timeout", type=float, default=900.0, help="longest wait for the compiles [s] (default 900)")
    args = ap.parse_args(argv)
    paths = args.scenarios or [Path(p) for p in DEFAULT_SCENARIOS]
    t0 = time.perf_counter()
    try:
        done = warm(paths, lambda s: print(s, file=sys.stderr, flush=True), args.timeout)
    except ScenarioError as e:
        print(f"stack-warm: {e}", file=sys.stderr)
        return 2
    if not done:
        print(f"stack-warm: compiles still under way after {args.timeout:g} s; later runs will finish them",
              file=sys.stderr)
        return 3
    print(f"compiled code ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
