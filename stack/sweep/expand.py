"""From a sweep to its runs: overrides and axis values applied to the resolved base scenario, each run checked.

A run is what ``stack-run`` would get: a scenario (as the resolved file-format dict, which
:func:`stack.scenario.parse` reads) and a disturbance seed. Its key is a hash of exactly those two, after
resolution, so it names the run itself: the same run in another sweep, or after the sweep file was edited, has the
same key, and a changed base scenario gives new keys (which is what makes ``--resume`` safe).
"""

from __future__ import annotations

import copy
import dataclasses
import difflib
import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from typing import Any

from stack.core.config import ControllerConfig, PlannerConfig
from stack.rig_defaults import SCALED, scaled_defaults
from stack.core.params import file_key
from stack.scenario import Scenario, ScenarioError, file_value, parse, to_dict
from stack.sweep.spec import SEED, SweepError, SweepSpec, thaw

_SEGMENT = re.compile(r"^([A-Za-z_]\w*)((?:\[\d+\])*)$")
_INDEX = re.compile(r"\[(\d+)\]")


@dataclass(frozen=True, slots=True)
class Run:
    """One run of a sweep."""

    index: int
    """Position in the sweep (product order: the first axis varies slowest)."""
    key: str
    """Stable id: a hash of the resolved scenario and the seed."""
    params: tuple[tuple[str, Any], ...]
    """The axis values of this run as (path, value), in axis order (plain YAML values)."""
    seed: int
    """Disturbance seed."""
    scenario: str
    """The resolved scenario dict as JSON text (immutable, cheap to send to a worker)."""

    def scenario_dict(self) -> dict:
        """The scenario in file format, ready for :func:`stack.scenario.parse`."""
        return json.loads(self.scenario)


def split_path(path: str) -> list[str | int]:
    """``map.obstacles[0].box`` -> ``['map', 'obstacles', 0, 'box']``."""
    out: list[str | int] = []
    for seg in path.split("."):
        m = _SEGMENT.match(seg)
        if m is None:
            raise ValueError(f"bad path segment {seg!r}")
        out.append(m.group(1))
        out.extend(int(i) for i in _INDEX.findall(m.group(2)))
    return out


def _locate(d: dict, path: str) -> tuple[Any, str | int]:
    """The container holding ``path``'s last element and its key; ValueError naming what is wrong."""
    parts = split_path(path)
    node: Any = d
    walked = ""
    for i, part in enumerate(parts):
        last = i == len(parts) - 1
        if isinstance(part, int):
            if not isinstance(node, list):
                raise ValueError(f"'{walked}' is not a list; [{part}] cannot index it")
            if part >= len(node):
                raise ValueError(f"'{walked}' has {len(node)} entries; [{part}] is out of range")
            here = f"{walked}[{part}]"
        else:
            if not isinstance(node, dict):
                raise ValueError(f"'{walked}' is a value, not a section; it has no key '{part}'")
            if part not in node:
                where = f" in '{walked}'" if walked else ""
                close = difflib.get_close_matches(part, list(node), n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                raise ValueError(f"unknown scenario key '{part}'{where}{hint}; allowed: {', '.join(node)}")
            here = f"{walked}.{part}" if walked else part
        if last:
            return node, part
        node = node[part]
        walked = here
    raise ValueError("empty path")  # unreachable: split_path never returns an empty list


def set_path(d: dict, path: str, value: Any) -> None:
    """Set ``path`` in the file-format dict ``d`` in place (which must already hold the key)."""
    node, key = _locate(d, path)
    old = node[key]
    # An integer where the resolved file has a float (start.x: 12) is the same number; storing it as the
    # float keeps the run key independent of how the number was typed.
    if isinstance(old, float) and isinstance(value, int) and not isinstance(value, bool):
        value = float(value)
    node[key] = value


PRESET = "vehicle.preset"
"""The axis that swaps the whole rig: its value is a preset's name (:data:`stack.core.rigs.PRESETS`)."""


def set_preset(d: dict, name: Any, base: Scenario) -> None:
    """Make the resolved ``d`` (of ``base``) a scenario of the rig preset ``name``: its vehicle the preset's, and every
    rig-scaled key (:data:`stack.rig_defaults.SCALED`) the base left at its default dropped, so that the new rig
    scales it for itself (the resolved file writes every key out; a value equal to the base rig's scaled default
    is taken as the default)."""
    d["vehicle"] = {"preset": name}
    planner, controller = scaled_defaults(base.vehicle, PlannerConfig(), ControllerConfig(), {})
    for section, defaults in (("planner", planner), ("controller", controller), ("planner.refine", planner.refine)):
        node = d.get("planner", {}).get("refine", {}) if section == "planner.refine" else d.get(section, {})
        fields = {file_key(f): f for f in dataclasses.fields(defaults)}
        for key in SCALED[section]:
            if key in node and node[key] == file_value(defaults, fields[key]):
                del node[key]


def run_key(scenario: dict, seed: int) -> str:
    """16 hex digits of SHA-256 over the canonical JSON of the resolved scenario and the seed."""
    text = json.dumps({"scenario": scenario, "seed": seed}, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def _points(spec: SweepSpec):
    if not spec.axes:
        return [()]
    if spec.combine == "zip":
        return list(zip(*(a.values for a in spec.axes)))
    return itertools.product(*(a.values for a in spec.axes))


def _blame(spec: SweepSpec, err: ScenarioError) -> str:
    """The sweep key responsible for a scenario error: the axis or override whose path the error is about."""
    k = err.key
    for a in spec.axes:
        for p in a.paths:
            if p == k or k.startswith(p + ".") or k.startswith(p + "[") or p.startswith(k + ".") or p.startswith(k + "["):
                return f"axes.{a.name}"
    for p, _ in spec.overrides:
        if p == k or k.startswith(p + ".") or p.startswith(k + "."):
            return f"overrides.{p}"
    return "axes" if spec.axes else "scenario"


def expand(spec: SweepSpec, base: Scenario) -> tuple[Run, ...]:
    """Every run of the sweep, each parsed once (identical scenarios once in all) so that errors come before any work."""
    d0 = to_dict(base)
    seed0 = 0
    for p, v in spec.overrides:
        if p == SEED:
            seed0 = v
            continue
        try:
            set_path(d0, p, thaw(v))
        except ValueError as e:
            raise SweepError(spec.source, f"overrides.{p}", str(e)) from None
    for a in spec.axes:
        for p in a.paths:
            if p not in (SEED, PRESET):
                try:
                    _locate(d0, p)
                except ValueError as e:
                    raise SweepError(spec.source, f"axes.{a.name}", str(e)) from None
    resolved: dict[str, tuple[str, dict]] = {}
    runs = []
    for index, point in enumerate(_points(spec)):
        d = copy.deepcopy(d0)
        seed = seed0
        params = []
        pairs = [(p, thaw(v)) for a, values in zip(spec.axes, point) for p, v in zip(a.paths, values)]
        for p, v in pairs:  # the rig first: the other axes' keys then go over the preset's scenario
            if p == PRESET:
                set_preset(d, v, base)
        for p, v in pairs:
            if p == SEED:
                seed = v
            elif p != PRESET:
                set_path(d, p, v)
                node, k = _locate(d, p)
                v = node[k]
            params.append((p, v))
        text = json.dumps(d, sort_keys=True)
        if text not in resolved:
            try:
                sc = parse(d, f"{spec.source} run {index}", default_name=base.name)
            except ScenarioError as e:
                shown = ", ".join(f"{p}={v}" for p, v in params)
                raise SweepError(spec.source, _blame(spec, e),
                                 f"run {index} ({shown}) is not a valid scenario: {e.key or 'file'}: {e.message}") from None
            canonical = to_dict(sc)
            resolved[text] = (json.dumps(canonical, sort_keys=True), canonical)
        scenario_json, canonical = resolved[text]
        runs.append(Run(index, run_key(canonical, seed), tuple(params), seed, scenario_json))
    keys = {}
    for r in runs:
        if r.key in keys:
            raise SweepError(spec.source, "axes", f"runs {keys[r.key]} and {r.index} are the same run "
                                                  f"(same resolved scenario and seed); remove the duplicate values")
        keys[r.key] = r.index
    return tuple(runs)
