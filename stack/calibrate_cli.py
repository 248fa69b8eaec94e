"""``stack-calibrate SCENARIO [--seed N] [--out FILE]``: drive the scenario's simulated rig through the calibration
pattern (:mod:`stack.calibrate`) and write what it estimated, for ``stack-run SCENARIO --calibration FILE``.

Writes FILE (default ``logs/<name>/calibration-seed<N>.yaml``) and beside it ``<FILE stem>.png``, the drive from
above and the estimates against time within one sigma with the simulated rig's values, and the same as a Rerun
recording, ``<FILE stem>.rrd``. Exit codes: 0 done, 2 bad input (the message names the file and the key).
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import yaml

from stack.console import run_command
from stack.core.errors import ScenarioError


def _parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="stack-calibrate", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", help="scenario YAML file: its vehicle, disturbances (the model error), sensors and "
                                     "observer settings")
    ap.add_argument("--seed", type=int, default=0, help="disturbance seed of the drive (default 0)")
    ap.add_argument("--out", metavar="FILE", help="calibration file to write (default "
                                                  "logs/<name>/calibration-seed<N>.yaml); its folder is created")
    ap.add_argument("--debug", action="store_true", help="show tracebacks")
    return ap


def run(args) -> int:
    from stack.calibrate import drive, to_yaml_dict
    from stack.scenario import load

    sc = load(args.scenario)
    out = Path(args.out) if args.out else Path("logs") / sc.name / f"calibration-seed{args.seed}.yaml"
    if out.exists() and out.is_dir():
        raise ScenarioError(str(out), "", "is a directory; --out names the calibration file to write")
    print(f"calibration drive of {sc.name} (seed {args.seed}): forward in open space ...", flush=True)
    d = drive(sc, args.seed)
    cal, pat, rig = d.calibration.estimate, d.pattern, d.simulated
    print(f"drove {pat.length:.0f} m in {pat.duration:.0f} s: straights and turns of {pat.radius:.1f} m radius, "
          f"both ways round, twice")
    rows = (("hitch offset", cal.hitch_offset, cal.hitch_offset_std, rig.hitch_offset, "m", 1.0),
            ("trailer wheelbase", cal.trailer_wheelbase, cal.trailer_wheelbase_std, rig.trailer_wheelbase, "m", 1.0),
            ("hitch sensor bias", cal.hitch_bias, cal.hitch_bias_std, d.hitch_bias, "deg", math.degrees(1.0)))
    for name, value, sigma, true, unit, scale in rows:
        print(f"  {name:18s} {value * scale:8.4f} +- {sigma * scale:.4f} {unit}   (simulated {true * scale:.4f}, "
              f"error {(value - true) * scale:+.4f})")
    out.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(to_yaml_dict(d.calibration, sc.name, args.seed), sort_keys=False)
    out.write_text(f"# stack-calibrate {args.scenario} --seed {args.seed}\n{text}", encoding="utf-8")
    picture, recording = out.with_suffix(".png"), out.with_suffix(".rrd")
    _draw(d, picture)
    from stack.sinks.calibration_recording import record_calibration

    record_calibration(recording, d.t, d.x, d.geometry, d.simulated, d.hitch_bias,
                       f"{sc.name}-calibration-seed{args.seed}")
    print(f"wrote {out}, {picture} and {recording}; use it with: stack-run {args.scenario} --calibration {out}")
    return 0


def _draw(d, path: Path) -> None:
    """The drive from above, and the estimates within one sigma against time, with the simulated values."""
    import numpy as np
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from stack.calibrate import trailer_path
    from stack.core.records import GEOMETRY_COLUMNS

    g = dict(zip(GEOMETRY_COLUMNS, d.geometry.T))
    fig = Figure(figsize=(12, 7.5), layout="constrained")
    FigureCanvasAgg(fig)
    grid = fig.add_gridspec(3, 2, width_ratios=[1.1, 1])
    top = fig.add_subplot(grid[:, 0])
    trailer = trailer_path(d)
    top.plot(d.x[:, 0], d.x[:, 1], color="tab:blue", lw=1.2, label="car rear axle")
    top.plot(trailer[:, 0], trailer[:, 1], color="tab:green", lw=1.2, label="trailer axle")
    top.plot(*d.x[0, :2], "ko", label="start")
    top.set_aspect("equal")
    top.set(xlabel="x [m]", ylabel="y [m]", title=f"calibration drive: {d.pattern.length:.0f} m forward in "
                                                 f"{d.pattern.duration:.0f} s")
    top.legend(loc="best", fontsize=8)
    c = d.calibration.estimate
    panels = (("hitch_offset", "hitch_offset_std", d.simulated.hitch_offset, "hitch offset L_H [m]", 1.0),
              ("trailer_wheelbase", "trailer_wheelbase_std", d.simulated.trailer_wheelbase,
               "trailer wheelbase L_T [m]", 1.0),
              ("hitch_bias", "hitch_bias_std", d.hitch_bias, "hitch sensor bias [deg]", float(np.degrees(1.0))))
    for i, (key, std, true, title, scale) in enumerate(panels):
        ax = fig.add_subplot(grid[i, 1])
        mean, sd = g[key] * scale, g[std] * scale
        ax.fill_between(d.t, mean - sd, mean + sd, color="tab:blue", alpha=0.2, lw=0, label="estimate +- sigma")
        ax.plot(d.t, mean, color="tab:blue", lw=1.2)
        ax.axhline(true * scale, color="tab:red", ls="--", lw=1.0, label="simulated")
        ax.set(title=title, xlabel="t [s]" if i == 2 else None)
        ax.legend(loc="upper right", fontsize=8)
    fig.suptitle(f"L_H {c.hitch_offset:.3f} +- {c.hitch_offset_std:.3f} m, L_T {c.trailer_wheelbase:.3f} +- "
                 f"{c.trailer_wheelbase_std:.3f} m, hitch bias {np.degrees(c.hitch_bias):.2f} +- "
                 f"{np.degrees(c.hitch_bias_std):.2f} deg")
    fig.savefig(path, dpi=100)


def main(argv: list[str] | None = None) -> int:
    """Console entry point."""
    return run_command(argv, lambda: run(_parser().parse_args(argv)), (ScenarioError,))


if __name__ == "__main__":
    sys.exit(main())
