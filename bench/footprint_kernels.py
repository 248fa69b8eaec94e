"""The search's footprint checks: numpy array expressions against the compiled (numba) loops, side by side.

What the planner asks thousands of times a plan, on the shapes it asks them (a node's branches of ten samples
each), on the shipped `bay_narrow_lane` map where many samples are near contact:

- ``screen``: hitch limit, disc pre-check against the exact clearance grid, the exact polygon test of the
  samples the discs cannot vouch for, and the clearance estimate of each branch (SafetyChecker.screen against
  the two numpy passes it replaced, kept here as the reference);
- ``collides``: the exact body-versus-map test of a few doubtful samples (FootprintChecker.collides against the
  numpy separating-axis formulation it replaced);
- ``centres``: the disc centres of a branch (DiscCover.centres against the broadcast numpy expression).

The two of each pair run interleaved, call for call, so they share the machine's load; medians of per-call
wall times. The results of each pair are checked equal before timing.

    python bench/footprint_kernels.py [--calls 3000] [--out bench/results]
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from provenance import command, git_commit, load_average
from stack.core.footprint import body_polygons
from stack.core.geometry import separation, signed_distance
from stack.core.kinematics import state_from_trailer
from stack.core.map_context import MapContext
from stack.core.world import bounds_clearance
from stack.planning import clearance_cap
from stack.planning.safety import SafetyChecker
from stack.scenario import load


def numpy_centres(cover, x, p):
    """DiscCover.centres as broadcast numpy expressions (the formulation before the compiled loop)."""
    unit = np.empty(x.shape[:-1] + (2, 2))
    unit[..., 0] = np.cos(x[..., 2:4])
    unit[..., 1] = np.sin(x[..., 2:4])
    car_axle = x[..., None, :2]
    trailer = car_axle - p.hitch_offset * unit[..., 0:1, :] - p.trailer_wheelbase * unit[..., 1:2, :]
    n_car = len(cover.car_offsets)
    out = np.empty(x.shape[:-1] + (cover.count, 2))
    out[..., :n_car, :] = car_axle + cover.car_offsets[:, None] * unit[..., 0:1, :]
    out[..., n_car:, :] = trailer + cover.trailer_offsets[:, None] * unit[..., 1:2, :]
    return out


def _obstacle_groups(obstacles) -> list[np.ndarray]:
    """The obstacles stacked by vertex count, ``[M_k, n_k, 2]``, as the numpy formulation took them."""
    by_n: dict[int, list[np.ndarray]] = {}
    for poly in obstacles:
        by_n.setdefault(len(poly), []).append(poly)
    return [np.stack(v) for v in by_n.values()]


def numpy_collides(checker, x, margin):
    """FootprintChecker.collides as numpy array expressions (the formulation before the compiled loop)."""
    polys = body_polygons(x, checker.params)
    hit = bounds_clearance(polys, checker.world.bounds).min(axis=-1) < margin
    flat = polys.reshape(-1, 2, 4, 2)
    hit_flat = hit.reshape(-1).copy()
    body_c = flat.mean(axis=-2)
    body_r = np.linalg.norm(flat - body_c[..., None, :], axis=-1).max(axis=-1)
    for g in _obstacle_groups(checker.world.obstacles):
        c = g.mean(axis=1)
        r = np.linalg.norm(g - c[:, None, :], axis=-1).max(axis=1)
        near = np.linalg.norm(body_c[:, :, None, :] - c, axis=-1) < body_r[..., None] + r + margin
        f, b, m = np.nonzero(near & ~hit_flat[:, None, None])
        if f.size == 0:
            continue
        sep = separation(flat[f, b], g[m])
        close = sep < margin
        sep[close] = signed_distance(flat[f[close], b[close]], g[m[close]])
        hit_flat[f[sep < margin]] = True
    return hit_flat.reshape(hit.shape)


def numpy_screen(safety, x):
    """SafetyChecker.screen as the two numpy passes it replaced (safe, then the clearance estimate)."""
    p, cover = safety.footprint.params, safety.cover
    ok = np.all(np.abs(x[..., 2] - x[..., 3]) <= safety.hitch_limit, axis=-1)
    sub = x[ok]
    clear = safety.grid.lower_bound(numpy_centres(cover, sub, p)) >= cover.radii + safety.margin
    doubtful = ~np.all(clear, axis=-1)
    ok_sub = np.ones(len(sub), dtype=bool)
    if doubtful.any():
        hit = np.zeros(doubtful.shape, dtype=bool)
        hit[doubtful] = numpy_collides(safety.footprint, sub[doubtful], safety.margin)
        ok_sub = ~hit.any(axis=-1)
    ok[np.nonzero(ok)[0]] = ok_sub
    gap = safety.grid.lower_bound(numpy_centres(cover, x, p)) - cover.radii + cover.side_offsets(p)
    return ok, gap.min(axis=(-1, -2))


def branch_sets(rng, world_bounds, count: int) -> list[np.ndarray]:
    """``count`` node expansions' worth of branches ``[3, 10, 4]``: the trailer axle scattered over the map."""
    x0, y0, x1, y1 = world_bounds
    sets = []
    for _ in range(count):
        pose = (rng.uniform(x0 + 2, x1 - 2), rng.uniform(y0 + 2, y1 - 2), rng.uniform(-math.pi, math.pi),
                rng.uniform(-0.4, 0.4))
        walk = pose + np.cumsum(rng.normal(0.0, [0.1, 0.1, 0.02, 0.03], (3, 10, 4)), axis=1)
        sets.append(np.stack([[state_from_trailer(*q, safety_p) for q in b] for b in walk]))
    return sets


def timed(fn, *args) -> float:
    t = time.perf_counter()
    fn(*args)
    return time.perf_counter() - t


def main() -> int:
    global safety_p
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=3000)
    ap.add_argument("--out", type=Path, default=Path("bench/results"))
    args = ap.parse_args()
    sc = load("scenarios/bay_narrow_lane.yaml")
    safety_p = sc.vehicle
    world = MapContext.build(sc.world, sc.vehicle, clearance_cap(sc.vehicle, sc.planner))
    safety = SafetyChecker.build(world, sc.planner)
    sets = branch_sets(np.random.default_rng(0), sc.world.bounds, args.calls)
    load_before = load_average()
    pairs = {
        "screen": (lambda x: numpy_screen(safety, x), safety.screen),
        "collides": (lambda x: numpy_collides(safety.footprint, x[0, :4], safety.margin),
                     lambda x: safety.footprint.collides(x[0, :4], safety.margin)),
        "centres": (lambda x: numpy_centres(safety.cover, x, sc.vehicle), lambda x: safety.cover.centres(x, sc.vehicle)),
    }
    rows = []
    for name, (old, new) in pairs.items():
        for x in sets[:200]:  # the same answers, and the compiled loops loaded before timing
            a, b = old(x), new(x)
            for u, v in zip(a if isinstance(a, tuple) else (a,), b if isinstance(b, tuple) else (b,)):
                np.testing.assert_allclose(u, v, rtol=0.0, atol=1e-12)
        t_old, t_new = [], []
        for x in sets:
            t_old.append(timed(old, x))
            t_new.append(timed(new, x))
        med_old, med_new = float(np.median(t_old)) * 1e6, float(np.median(t_new)) * 1e6
        rows.append({"call": name, "numpy_median_us": round(med_old, 1), "compiled_median_us": round(med_new, 1),
                     "speedup": round(med_old / med_new, 1)})
    meta = {"date": time.strftime("%Y-%m-%d %H:%M"), "machine": platform.machine(), "python": platform.python_version(),
            "commit": git_commit(), "command": command(), "load_before": load_before, "load_after": load_average(),
            "calls": args.calls}
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "footprint_kernels.json").write_text(json.dumps({"meta": meta, "rows": rows}, indent=2) + "\n")
    lines = ["# Footprint kernels: numpy against compiled (numba)", "",
             f"{meta['date']}, {meta['machine']}, {meta['python']}, commit {meta['commit']}, command "
             f"`{meta['command']}`, load average {meta['load_before']} before and {meta['load_after']} after.", "",
             __doc__.split("\n\n")[1].strip(), "",
             f"Per-call wall time, median over {args.calls} calls each, the two interleaved call for call.", "",
             "| call | numpy median [us] | compiled median [us] | speed-up |", "|---|---|---|---|"]
    lines += [f"| {r['call']} | {r['numpy_median_us']} | {r['compiled_median_us']} | {r['speedup']}x |" for r in rows]
    (args.out / "footprint_kernels.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
