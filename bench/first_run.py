"""The first ``stack-run scenarios/parallel.yaml`` on a machine against the runs after it: empty compile caches
(CasADi's libraries in ``$STACK_CACHE_DIR``, numba's in ``$NUMBA_CACHE_DIR``, both fresh folders), then, once
the detached compiles it started have finished, ``--later`` more runs on what they left.

    python bench/first_run.py [--later 3] [--warm-numba | --install]

``--warm-numba`` keeps numba's cache of the checkout (a clone whose kernels were compiled at install) so only
CasADi's cache starts empty. ``--install`` runs ``stack-warm`` on the empty caches first, as ``make install`` does
(timed apart: the first run is then the Quickstart's first ``make run`` after the install). Writes
bench/results/first_run[_warm_numba|_install].md and .json. Run it alone.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from provenance import command, git_commit, load_average

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "scenarios" / "parallel.yaml"


def _run(env: dict, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "stack.cli", str(SCENARIO), "--out", str(out)], env=env, check=True,
                   capture_output=True, text=True, timeout=900)
    return time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--later", type=int, default=3)
    group = ap.add_mutually_exclusive_group()
    group.add_argument("--warm-numba", action="store_true")
    group.add_argument("--install", action="store_true")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    args = ap.parse_args()
    load_before = load_average()
    with tempfile.TemporaryDirectory(prefix="first-run-") as tmp:
        base = Path(tmp)
        env = {**os.environ, "STACK_CACHE_DIR": str(base / "casadi")}
        if not args.warm_numba:
            env["NUMBA_CACHE_DIR"] = str(base / "numba")
        install = None
        if args.install:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-m", "stack.warm"], env=env, check=True, capture_output=True, text=True,
                           timeout=1800)
            install = time.perf_counter() - t0
        first = _run(env, base / "run0")
        t0 = time.perf_counter()
        while list((base / "casadi").glob("*/*.building")):
            time.sleep(0.5)
        behind = time.perf_counter() - t0
        later = [_run(env, base / f"run{i + 1}") for i in range(args.later)]
    later_median = sorted(later)[len(later) // 2]
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(), "command": command(),
            "load_before": load_before, "load_after": load_average()}
    result = {"first_s": first, "background_after_s": behind, "later_s": later, "later_median_s": later_median,
              "ratio": first / later_median, "warm_numba": args.warm_numba, "install_s": install}
    text = "\n".join([
        "# The first stack-run on a machine against the later ones", "",
        f"{meta['when']}, commit {meta['commit']}, command `{meta['command']}`, load average {meta['load_before']} "
        f"before and {meta['load_after']} after, run alone.", "",
        f"`stack-run scenarios/parallel.yaml` in fresh processes, wall time: empty CasADi cache"
        f"{' (numba cache of the checkout kept)' if args.warm_numba else ' and empty numba cache'}"
        f"{', then `stack-warm` as `make install` runs it' if args.install else ''}. The first run "
        "goes on interpreted while a detached, niced process compiles what it still needs one library at a time; the "
        "later runs start once those compiles are done.", "",
        "| run | wall s |", "|---|---|",
        *([f"| `stack-warm` (the install step) | {install:.1f} |"] if install is not None else []),
        f"| first | {first:.2f} |",
        f"| (the detached compiles went on for) | {behind:.1f} more |",
        *[f"| later {i + 1} | {t:.2f} |" for i, t in enumerate(later)], "",
        f"First over the later runs' median: {result['ratio']:.1f}x.", ""])
    args.out.mkdir(parents=True, exist_ok=True)
    name = "first_run_warm_numba" if args.warm_numba else "first_run_install" if args.install else "first_run"
    (args.out / f"{name}.json").write_text(json.dumps({"meta": meta, **result}, indent=1) + "\n")
    (args.out / f"{name}.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
