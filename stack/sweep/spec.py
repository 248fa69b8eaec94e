"""Sweep files (format v1): a base scenario, the axes to vary and how they combine; read and checked here.

A run parameter is named by its key path in the scenario file format (``start.x``, ``start.yaw_deg``,
``controller.horizon``, ``disturbances.steer_bias_deg``, ``map.obstacles[0].box``) or is ``seed``, the
disturbance seed ``stack-run --seed`` takes. Whether a path exists in the scenario is checked later, against the
resolved base scenario (:mod:`stack.sweep.expand`); this module checks the file's own shape.
"""

from __future__ import annotations

import math
import re
import zlib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from stack.scenario import ScenarioError
# The scenario module's YAML conventions (no aliases, duplicate keys rejected, one-line messages) apply to
# sweep files too; reusing them keeps one YAML dialect in the project.
from stack.scenario import _Reader as _ScenarioReader, _suggest, read_yaml_file

FORMAT_VERSION = 1
MAX_RUNS = 1_000_000
"""A sweep larger than this is almost surely a typo in a grid (and its expansion would exhaust memory)."""
SEED = "seed"
"""The run parameter that is the disturbance seed rather than a scenario key."""
TOP_KEYS = ("version", "name", "scenario", "runs", "combine", "sample_seed", "overrides", "axes")
COMBINE = ("product", "zip")
SPEC_KINDS = ("linspace", "range", "uniform", "normal")
RANDOM_DECIMALS = 6
"""Random samples are rounded (to a micrometre or a micro-degree) so that tables and run keys read cleanly."""
GRID_DECIMALS = 9
"""linspace points are rounded so that 4.2 + 0.8 prints as 5.0, not 5.000000000000001."""

_PATH = re.compile(r"^[A-Za-z_]\w*(\[\d+\])*(\.[A-Za-z_]\w*(\[\d+\])*)*$")


class SweepError(ScenarioError):
    """A sweep file that cannot be used; names the file, the key path and what was expected."""


@dataclass(frozen=True, slots=True)
class Axis:
    """One axis: one parameter, or several varied together (a compound key ``"start.y, start.yaw_deg"``)."""

    name: str
    """The key as written in the file, for messages."""
    paths: tuple[str, ...]
    """Parameter paths this axis sets."""
    values: tuple[tuple[Any, ...], ...]
    """The axis points in order, each one value per path (frozen: lists as tuples)."""


@dataclass(frozen=True, slots=True)
class SweepSpec:
    """A checked sweep file."""

    name: str
    """Sweep name (default: the file stem); names the output folder."""
    source: str
    """The sweep file as given, for messages."""
    scenario: Path
    """The base scenario file (the file's ``scenario`` resolved against the sweep file's folder)."""
    combine: str
    """'product' (every combination, the first axis varying slowest) or 'zip' (the i-th point of every axis)."""
    axes: tuple[Axis, ...]
    """The axes in file order."""
    overrides: tuple[tuple[str, Any], ...]
    """Fixed (path, value) settings applied to every run before the axes."""
    runs: int | None
    """The number of runs the file declares, checked against the expansion; None when not declared."""
    sample_seed: int
    """Seed of the random axes (each axis draws from its own stream, so adding an axis leaves the others alone)."""

    @property
    def n_runs(self) -> int:
        """How many runs the axes make."""
        if not self.axes:
            return 1
        if self.combine == "zip":
            return len(self.axes[0].values)
        return math.prod(len(a.values) for a in self.axes)


def freeze(v: Any) -> Any:
    """Lists and dicts as tuples (and sorted item tuples) so specs stay immutable values."""
    if isinstance(v, list):
        return tuple(freeze(x) for x in v)
    if isinstance(v, dict):
        return ("__dict__", tuple((k, freeze(x)) for k, x in v.items()))
    return v


def thaw(v: Any) -> Any:
    """The inverse of :func:`freeze`: the plain YAML value the scenario reader expects."""
    if isinstance(v, tuple):
        if len(v) == 2 and v[0] == "__dict__":
            return {k: thaw(x) for k, x in v[1]}
        return [thaw(x) for x in v]
    return v


class _Reader(_ScenarioReader):
    error = SweepError

    def numbers(self, v: Any, key: str, n: int, integer: bool = False) -> list:
        if not isinstance(v, list) or len(v) != n:
            self.fail(key, f"expected a list of {n} {'integers' if integer else 'numbers'}, got {v!r}")
        return [self.number(x, f"{key}[{i}]", integer) for i, x in enumerate(v)]

    def path(self, p: str, key: str) -> str:
        p = p.strip()
        if p != SEED and not _PATH.match(p):
            self.fail(key, f"'{p}' is not a key path; write scenario keys as in the file, joined by dots "
                           "(start.x, controller.horizon, map.obstacles[0].box) or 'seed'")
        return p


def _random_points(r: _Reader, kind: str, params: Any, n: int, paths: tuple[str, ...], key: str,
                   rng: np.random.Generator) -> tuple[tuple, ...]:
    per_path = [params] if len(paths) == 1 else params
    if len(paths) > 1 and (not isinstance(params, list) or len(params) != len(paths)):
        r.fail(f"{key}.{kind}", f"expected one [a, b] pair per path ({len(paths)}), got {params!r}")
    cols = []
    for i, (p, pr) in enumerate(zip(paths, per_path)):
        where = f"{key}.{kind}" if len(paths) == 1 else f"{key}.{kind}[{i}]"
        a, b = r.numbers(pr, where, 2)
        if p == SEED:
            r.fail(key, "the seed cannot be random; give seeds as a list or a range")
        if kind == "uniform":
            if b < a:
                r.fail(where, f"expected [low, high] with low <= high, got {pr!r}")
            col = rng.uniform(a, b, n)
        else:
            if b < 0:
                r.fail(where, f"expected [mean, std] with std >= 0, got {pr!r}")
            col = rng.normal(a, b, n)
        cols.append([round(float(v), RANDOM_DECIMALS) for v in col])
    return tuple(zip(*cols))


def _axis_paths(r: _Reader, name: Any) -> tuple[str, tuple[str, ...]]:
    """The axis' key path for messages and the parameter paths its (possibly compound) name lists."""
    if not isinstance(name, str):
        r.fail("axes", f"axis keys must be strings, got {name!r}")
    key = f"axes.{name}"
    paths = tuple(r.path(p, key) for p in name.split(","))
    if len(set(paths)) != len(paths):
        r.fail(key, "names a path twice")
    return key, paths


def _listed_points(r: _Reader, value: list, paths: tuple[str, ...], key: str) -> tuple[tuple, ...]:
    """Points written out as a list: plain values for one path, one list of values per point for several."""
    if not value:
        r.fail(key, "needs at least one value")
    if len(paths) == 1:
        return tuple((freeze(v),) for v in value)
    points = []
    for i, v in enumerate(value):
        if not isinstance(v, list) or len(v) != len(paths):
            r.fail(f"{key}[{i}]", f"expected a list of {len(paths)} values (one per path), got {v!r}")
        points.append(tuple(freeze(x) for x in v))
    return tuple(points)


def _spec_kind(r: _Reader, value: dict, key: str) -> str:
    """Which one of SPEC_KINDS a mapping axis uses (its only other allowed key is ``samples``)."""
    kinds = [k for k in value if k in SPEC_KINDS]
    extra = [k for k in value if k not in SPEC_KINDS + ("samples",)]
    if extra:
        r.fail(f"{key}.{extra[0]}", f"unknown key{_suggest(str(extra[0]), SPEC_KINDS + ('samples',))}; "
                                    f"allowed: {', '.join(SPEC_KINDS)}, samples")
    if len(kinds) != 1:
        r.fail(key, f"expected a list of values or exactly one of {', '.join(SPEC_KINDS)}")
    return kinds[0]


def _linspace_points(r: _Reader, raw: Any, key: str) -> tuple[tuple, ...]:
    """``linspace: [a, b, n]``: n evenly spaced points from a to b, both included."""
    a, b, n = r.numbers(raw, f"{key}.linspace", 3)
    n = r.number(n, f"{key}.linspace[2]", integer=True)
    if n < 1:
        r.fail(f"{key}.linspace[2]", f"the number of points must be >= 1, got {n}")
    return tuple((round(float(v), GRID_DECIMALS),) for v in np.linspace(a, b, n))


def _range_points(r: _Reader, raw: Any, key: str) -> tuple[tuple, ...]:
    """``range: [start, stop]`` or ``[start, stop, step]``: integers as Python's range gives them."""
    if not isinstance(raw, list) or len(raw) not in (2, 3):
        r.fail(f"{key}.range", f"expected [start, stop] or [start, stop, step] (integers, stop "
                               f"excluded), got {raw!r}")
    args = r.numbers(raw, f"{key}.range", len(raw), integer=True)
    if len(args) == 3 and args[2] == 0:
        r.fail(f"{key}.range[2]", "step must not be 0")
    points = tuple((v,) for v in range(*args))
    if not points:
        r.fail(f"{key}.range", f"range({', '.join(map(str, args))}) is empty")
    if len(points) > MAX_RUNS:
        r.fail(f"{key}.range", f"gives {len(points)} values, more than the limit of {MAX_RUNS}")
    return points


def _grid_points(r: _Reader, kind: str, value: dict, paths: tuple[str, ...], key: str) -> tuple[tuple, ...]:
    """A linspace or range axis: one path, its point count fixed by the grid."""
    if len(paths) > 1:
        r.fail(key, f"{kind} sets one path; give a compound axis its points as a list of lists")
    if "samples" in value:
        r.fail(f"{key}.samples", f"only random axes (uniform, normal) take samples; {kind} fixes its count")
    if kind == "linspace":
        return _linspace_points(r, value[kind], key)
    return _range_points(r, value[kind], key)


def _sampled_points(r: _Reader, kind: str, value: dict, paths: tuple[str, ...], key: str, name: str,
                    sample_seed: int) -> tuple[tuple, ...]:
    """A uniform or normal axis: ``samples`` draws from the axis' own random stream."""
    if "samples" not in value:
        r.fail(f"{key}.samples", f"is required with {kind}: how many values to draw")
    n = r.number(value["samples"], f"{key}.samples", integer=True)
    if not 1 <= n <= MAX_RUNS:
        r.fail(f"{key}.samples", f"must be within [1, {MAX_RUNS}], got {n}")
    # One stream per axis, keyed by its name: adding or reordering axes leaves each axis' samples alone.
    rng = np.random.default_rng([sample_seed, zlib.crc32(name.encode("utf-8"))])
    return _random_points(r, kind, value[kind], n, paths, key, rng)


def _check_seeds(r: _Reader, paths: tuple[str, ...], points: tuple[tuple, ...], key: str) -> None:
    """Every value an axis gives the seed is an integer >= 0 (a bool is not a seed, though Python calls it int)."""
    for j, p in enumerate(paths):
        if p == SEED:
            for i, pt in enumerate(points):
                s = pt[j]
                if isinstance(s, bool) or not isinstance(s, int) or s < 0:
                    r.fail(f"{key}[{i}]", f"seeds must be integers >= 0, got {s!r}")


def _axis(r: _Reader, name: Any, value: Any, sample_seed: int) -> Axis:
    key, paths = _axis_paths(r, name)
    if isinstance(value, list):
        points = _listed_points(r, value, paths, key)
    elif isinstance(value, dict):
        kind = _spec_kind(r, value, key)
        if kind in ("linspace", "range"):
            points = _grid_points(r, kind, value, paths, key)
        else:
            points = _sampled_points(r, kind, value, paths, key, name, sample_seed)
    else:
        r.fail(key, f"expected a list of values or a mapping with one of {', '.join(SPEC_KINDS)}, got {value!r}")
    _check_seeds(r, paths, points, key)
    return Axis(name, paths, points)


def _check_document(r: _Reader, data: Any) -> None:
    """The document is a mapping of known top-level keys in a format version this stack reads."""
    if data is None:
        r.fail("", "the file is empty; a sweep needs at least scenario and axes")
    if not isinstance(data, dict):
        r.fail("", f"expected a mapping of keys, got {type(data).__name__}")
    for k in data:
        if k not in TOP_KEYS:
            r.fail(str(k), f"unknown key{_suggest(str(k), TOP_KEYS)}; allowed: {', '.join(TOP_KEYS)}")
    if "version" in data and (isinstance(data["version"], bool) or data["version"] != FORMAT_VERSION):
        r.fail("version", f"this stack reads sweep format {FORMAT_VERSION}, got {data['version']!r}")


def _sweep_name(r: _Reader, data: dict, default_name: str) -> str:
    """The sweep name; it names the output folder, so it must be a plain folder name."""
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0") or name.startswith("."):
        r.fail("name", f"expected a plain name usable as a folder name, got {name!r}")
    return name


def _scenario_file(r: _Reader, data: dict, folder: Path) -> Path:
    """The base scenario file, resolved against the sweep file's folder; it must exist."""
    if "scenario" not in data:
        r.fail("scenario", "is required: the base scenario file, relative to this sweep file")
    if not isinstance(data["scenario"], str) or not data["scenario"]:
        r.fail("scenario", f"expected a file path, got {data['scenario']!r}")
    scenario = (folder / data["scenario"]).resolve()
    if not scenario.is_file():
        r.fail("scenario", f"no such file: {data['scenario']} (looked for {scenario})")
    return scenario


def _combine(r: _Reader, data: dict) -> str:
    combine = data.get("combine", "product")
    if combine not in COMBINE:
        r.fail("combine", f"expected one of {', '.join(COMBINE)}, got {combine!r}")
    return combine


def _sample_seed(r: _Reader, data: dict) -> int:
    sample_seed = r.number(data.get("sample_seed", 0), "sample_seed", integer=True)
    if sample_seed < 0:
        r.fail("sample_seed", f"must be >= 0, got {sample_seed}")
    return sample_seed


def _axes(r: _Reader, data: dict, sample_seed: int) -> tuple[Axis, ...]:
    raw_axes = data.get("axes") or {}
    if not isinstance(raw_axes, dict):
        r.fail("axes", "expected a mapping from key path to values, e.g. {start.x: [10, 12, 14], seed: {range: [0, 20]}}")
    return tuple(_axis(r, k, v, sample_seed) for k, v in raw_axes.items())


def _overrides(r: _Reader, data: dict) -> tuple[tuple[str, Any], ...]:
    """The fixed (path, value) settings, values frozen; a seed override must be a valid seed."""
    raw_over = data.get("overrides") or {}
    if not isinstance(raw_over, dict):
        r.fail("overrides", "expected a mapping from key path to value, e.g. {sim.settle_time: 4}")
    overrides = []
    for k, v in raw_over.items():
        if not isinstance(k, str):
            r.fail("overrides", f"keys must be strings, got {k!r}")
        p = r.path(k, f"overrides.{k}")
        if p == SEED and (isinstance(v, bool) or not isinstance(v, int) or v < 0):
            r.fail(f"overrides.{k}", f"the seed must be an integer >= 0, got {v!r}")
        overrides.append((p, freeze(v)))
    return tuple(overrides)


def _check_each_path_set_once(r: _Reader, overrides: tuple[tuple[str, Any], ...], axes: tuple[Axis, ...]) -> None:
    """No path is set by two overrides or axes: which one would win is not something a file should leave open."""
    seen: dict[str, str] = {}
    for where, paths in [(f"overrides.{p}", (p,)) for p, _ in overrides] + [(f"axes.{a.name}", a.paths) for a in axes]:
        for p in paths:
            if p in seen:
                r.fail(where, f"sets '{p}', which {seen[p]} already sets")
            seen[p] = where


def _check_zip_lengths(r: _Reader, combine: str, axes: tuple[Axis, ...]) -> None:
    if combine == "zip" and axes:
        n0 = len(axes[0].values)
        for a in axes[1:]:
            if len(a.values) != n0:
                r.fail(f"axes.{a.name}", f"has {len(a.values)} values but axes.{axes[0].name} has {n0}; "
                                         "with combine: zip every axis needs the same number")


def _checked_run_count(r: _Reader, data: dict, spec: SweepSpec) -> int | None:
    """The run count the file declares (None when it declares none), checked against what its axes make."""
    n = spec.n_runs
    if n > MAX_RUNS:
        r.fail("axes", f"the axes make {n} runs, more than the limit of {MAX_RUNS}")
    if "runs" not in data:
        return None
    runs = r.number(data["runs"], "runs", integer=True)
    if runs != n:
        how = " x ".join(str(len(a.values)) for a in spec.axes) if spec.combine == "product" else f"zip of {n}"
        r.fail("runs", f"the file declares {runs} runs but its axes make {n} ({how or 'no axes'}); "
                       "fix the axes or the count")
    return runs


def parse_sweep(data: Any, source: str, folder: Path, default_name: str = "sweep") -> SweepSpec:
    """Check a parsed sweep document; ``folder`` is where a relative ``scenario`` path starts."""
    r = _Reader(source)
    _check_document(r, data)
    name = _sweep_name(r, data, default_name)
    scenario = _scenario_file(r, data, folder)
    combine = _combine(r, data)
    sample_seed = _sample_seed(r, data)
    axes = _axes(r, data, sample_seed)
    overrides = _overrides(r, data)
    _check_each_path_set_once(r, overrides, axes)
    _check_zip_lengths(r, combine, axes)
    spec = SweepSpec(name, source, scenario, combine, axes, overrides, None, sample_seed)
    return replace(spec, runs=_checked_run_count(r, data, spec))


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep file."""
    path = Path(path)
    data = read_yaml_file(path, SweepError, "sweep")
    return parse_sweep(data, str(path), path.resolve().parent, default_name=path.stem)
