"""How well the rig learns its own geometry, and what that does to the final error (issue 27's targets).

Two parts, each on unshipped layouts of the shipped classes (:func:`stress.unshipped`: bays, narrow bays, 60 deg
bays, alley docks, kerbside gaps, a long-trailer kerbside) at their default disturbances (model error: hitch offset
+5 cm, trailer wheelbase +3 cm, a 0.1 s steer lag; a 0.3 deg hitch-sensor bias):

1. the calibration drive (:mod:`stack.calibrate`) over ``--calibration-seeds`` seeds per rig: its errors on L_H,
   L_T and their sum, and how often each error lies within two of its own sigma;
2. the closed loop under each belief:

   - ``believed``: no observer, the tracker believes the scenario's vehicle (what the stack did before);
   - ``online``: the default, the observer estimating the lengths and the sensor bias during the manoeuvre;
   - ``calibrated``: the observer started from a calibration drive (its own seed);
   - ``trailer_pose``: online, with a GNSS receiver on the trailer (10 Hz, 2 cm, 0.5 deg), no calibration;
   - ``large``/``large_calibrated``: the model error raised to 15 cm on both lengths (signs alternating by seed).

   Per mode: outcomes, the final position and yaw errors' median and p99, the settled cross-track RMS median.

    python bench/geometry.py [--seeds 3] [--calibration-seeds 20] [--workers 2]

writes bench/results/geometry.md and .json.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
import yaml

from provenance import command, git_commit, load_average
from stack import calibrate
from stack.core.rig import actual_vehicle
from stack.scenario import parse, to_dict
from stack.sweep.execute import Task, run_all
from stack.sweep.executors import process_pool
from stack.sweep.expand import Run, run_key, set_path
from stress import unshipped

ROOT = Path(__file__).resolve().parents[1]
MODES = ("believed", "online", "calibrated", "trailer_pose", "large", "large_calibrated")


def _mode(sc, mode: str, seed: int):
    """The scenario as run in ``mode`` (see the module docstring)."""
    if mode.startswith("large"):
        sign = 1.0 if seed % 2 == 0 else -1.0
        me = dataclasses.replace(sc.disturbances.model_error, hitch_offset=0.15 * sign, trailer_wheelbase=-0.15 * sign)
        sc = dataclasses.replace(sc, disturbances=dataclasses.replace(sc.disturbances, model_error=me))
    if mode == "trailer_pose":
        gnss = dataclasses.replace(sc.sensors.trailer_pose, rate=10.0)
        return dataclasses.replace(sc, sensors=dataclasses.replace(sc.sensors, trailer_pose=gnss))
    if mode == "believed":
        return dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, estimate_bias=False))
    if mode.endswith("calibrated"):
        return calibrate.with_calibration(sc, calibrate.drive(sc, 1000 + seed).calibration)
    return sc


def tasks(layouts, seeds: int, modes, settings=()) -> list[tuple[dict, Task]]:
    out = []
    for layout, (cls, data) in enumerate(layouts):
        resolved = to_dict(parse(data, f"{cls} layout {layout}"))
        for path, value in settings:
            set_path(resolved, path, value)
        base = parse(resolved, f"{cls} layout {layout} with {dict(settings)}")
        for mode in modes:
            for seed in range(seeds):
                d = to_dict(_mode(base, mode, seed))
                meta = {"class": cls, "layout": layout, "mode": mode, "seed": seed}
                run = Run(len(out), run_key(d, seed), tuple(meta.items()), seed, json.dumps(d, sort_keys=True))
                out.append((meta, Task(run, f"geometry {cls} {layout} {mode} seed {seed}")))
    return out


def calibration_part(layouts, seeds: int) -> dict:
    """The calibration drive's errors over ``seeds`` seeds for each distinct rig of the layouts."""
    rigs = {}
    for cls, data in layouts:
        sc = parse(data, cls)
        rigs.setdefault(sc.vehicle, (cls, sc))
    out = {}
    for v, (cls, sc) in rigs.items():
        true = actual_vehicle(v, sc.disturbances.model_error)
        errs, sig = [], []
        for seed in range(seeds):
            cal = calibrate.drive(sc, seed).calibration
            c = cal.estimate
            errs.append((c.hitch_offset - true.hitch_offset, c.trailer_wheelbase - true.trailer_wheelbase,
                         c.hitch_offset + c.trailer_wheelbase - true.hitch_offset - true.trailer_wheelbase,
                         c.hitch_bias - sc.sensors.hitch_angle.bias))
            sig.append((c.hitch_offset_std, c.trailer_wheelbase_std, math.nan, c.hitch_bias_std))
            length, duration = cal.length, cal.duration
        e, s = np.abs(np.array(errs)), np.array(sig)
        out[f"{cls} rig (L_T {v.trailer_wheelbase} m)"] = {
            "seeds": seeds, "length_m": length, "duration_s": duration,
            "max_abs_error_m": {"hitch_offset": float(e[:, 0].max()), "trailer_wheelbase": float(e[:, 1].max()),
                                "sum": float(e[:, 2].max())},
            "rms_error_m": {"hitch_offset": float(np.sqrt((e[:, 0] ** 2).mean())),
                            "trailer_wheelbase": float(np.sqrt((e[:, 1] ** 2).mean())),
                            "sum": float(np.sqrt((e[:, 2] ** 2).mean()))},
            "hitch_bias_max_abs_error_deg": float(np.degrees(e[:, 3].max())),
            "within_2_sigma": {"hitch_offset": float((e[:, 0] <= 2 * s[:, 0]).mean()),
                               "trailer_wheelbase": float((e[:, 1] <= 2 * s[:, 1]).mean()),
                               "hitch_bias": float((e[:, 3] <= 2 * s[:, 3]).mean())}}
    return out


def row(meta: dict, record: dict) -> dict:
    m = record.get("metrics") or {}
    cl = m.get("runs", {}).get("closed_loop", {})
    return {**meta, "status": record.get("status"), "outcome": cl.get("outcome"),
            "collision": bool(cl.get("collision")), "final_position_error_m": cl.get("final_position_error_m"),
            "final_yaw_error_deg": cl.get("final_yaw_error_deg"),
            "rms_cross_track_settled_m": cl.get("rms_cross_track_settled_m"),
            "min_clearance_m": cl.get("min_clearance_m"), "geometry": m.get("geometry")}


def summarise(rows: list[dict]) -> dict:
    out = {}
    for mode in MODES:
        rs = [r for r in rows if r["mode"] == mode]
        if not rs:
            continue
        done = [r for r in rs if r["final_position_error_m"] is not None and r["outcome"] == "goal"]
        pos = np.array([r["final_position_error_m"] for r in done])
        yaw = np.array([r["final_yaw_error_deg"] for r in done])
        settled = np.array([r["rms_cross_track_settled_m"] for r in done if r["rms_cross_track_settled_m"] is not None])
        out[mode] = {"runs": len(rs), "goal": len(done), "collisions": sum(r["collision"] for r in rs),
                     "other": {o: sum(r["outcome"] == o for r in rs) for o in {r["outcome"] for r in rs}},
                     "final_position_p50_m": float(np.median(pos)) if pos.size else None,
                     "final_position_p99_m": float(np.percentile(pos, 99)) if pos.size else None,
                     "final_yaw_p50_deg": float(np.median(yaw)) if yaw.size else None,
                     "final_yaw_p99_deg": float(np.percentile(yaw, 99)) if yaw.size else None,
                     "settled_rms_p50_m": float(np.median(settled)) if settled.size else None}
    return out


def markdown(cal: dict, summary: dict, meta: dict) -> str:
    lines = ["# The rig's own geometry: calibration drive and closed loop", "",
             f"{meta['when']}, commit {meta['commit']}, command `{meta['command']}`, process pool of {meta['workers']}, "
             f"load average {meta['load_before']} before and {meta['load_after']} after, {meta['wall_s']:.0f} s.", "",
             "Unshipped layouts of the shipped classes at their default disturbances (model error hitch +5 cm, "
             "trailer wheelbase +3 cm, 0.1 s steer lag; hitch sensor bias 0.3 deg). See bench/geometry.py.", "",
             "## Calibration drive", "",
             "| rig | seeds | drive | max abs error L_H / L_T / sum [cm] | RMS L_H / L_T / sum [cm] | "
             "hitch bias max error [deg] | within 2 sigma L_H / L_T / bias |", "|" + "---|" * 7]
    for name, c in cal.items():
        mx, rms, w = c["max_abs_error_m"], c["rms_error_m"], c["within_2_sigma"]
        lines.append(f"| {name} | {c['seeds']} | {c['length_m']:.0f} m, {c['duration_s']:.0f} s | "
                     f"{100 * mx['hitch_offset']:.2f} / {100 * mx['trailer_wheelbase']:.2f} / {100 * mx['sum']:.2f} | "
                     f"{100 * rms['hitch_offset']:.2f} / {100 * rms['trailer_wheelbase']:.2f} / {100 * rms['sum']:.2f} | "
                     f"{c['hitch_bias_max_abs_error_deg']:.3f} | {100 * w['hitch_offset']:.0f} % / "
                     f"{100 * w['trailer_wheelbase']:.0f} % / {100 * w['hitch_bias']:.0f} % |")
    lines += ["", "## Closed loop", "",
              "| belief | runs | goal | collisions | other ends | final position p50 / p99 [cm] | final yaw p50 / p99 "
              "[deg] | settled cross-track RMS p50 [cm] |", "|" + "---|" * 8]
    for mode, s in summary.items():
        other = ", ".join(f"{k} {v}" for k, v in sorted(s["other"].items()) if k != "goal") or "-"

        def cm(v):
            return "-" if v is None else f"{100 * v:.1f}"

        def deg(v):
            return "-" if v is None else f"{v:.2f}"
        lines.append(f"| {mode} | {s['runs']} | {s['goal']} | {s['collisions']} | {other} | "
                     f"{cm(s['final_position_p50_m'])} / {cm(s['final_position_p99_m'])} | "
                     f"{deg(s['final_yaw_p50_deg'])} / {deg(s['final_yaw_p99_deg'])} | {cm(s['settled_rms_p50_m'])} |")
    return "\n".join(lines) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--calibration-seeds", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--modes", nargs="+", default=list(MODES), choices=MODES)
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "results")
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="a scenario key for every run (e.g. controller.observer.process_yaw_deg=0.06)")
    args = ap.parse_args()
    layouts = unshipped()
    load_before, t0 = load_average(), time.perf_counter()
    print("calibration drives ...", file=sys.stderr, flush=True)
    cal = calibration_part(layouts, args.calibration_seeds) if args.calibration_seeds else {}
    settings = tuple((k, yaml.safe_load(v)) for k, v in (item.split("=", 1) for item in args.set))
    todo = tasks(layouts, args.seeds, args.modes, settings)
    metas = {t.run.index: meta for meta, t in todo}
    rows: list[dict] = []

    def keep(record: dict) -> None:
        r = row(metas[record["index"]], record)
        rows.append(r)
        print(f"  {len(rows)}/{len(todo)} {r['class']} {r['layout']} {r['mode']} seed {r['seed']}: {r['outcome']}, "
              f"final {r['final_position_error_m']}", file=sys.stderr, flush=True)

    with process_pool(args.workers) as pool:
        run_all([t for _, t in todo], pool.executor, pool.slots, keep)
    meta = {"when": time.strftime("%Y-%m-%d %H:%M"), "commit": git_commit(), "command": command(), "settings": args.set,
            "workers": args.workers, "load_before": load_before, "load_after": load_average(),
            "wall_s": time.perf_counter() - t0}
    summary = summarise(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "geometry.json").write_text(json.dumps({"meta": meta, "calibration": cal, "closed_loop": summary,
                                                        "runs": rows}, indent=1) + "\n")
    text = markdown(cal, summary, meta)
    (args.out / "geometry.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
