"""The calibration file that ``stack-calibrate`` writes and scenarios and ``stack-run --calibration`` read: the rig's
lengths and its hitch sensor's bias with their standard deviations, and where they start the tracker's observer.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stack.core.config import ObserverConfig
from stack.core.errors import ScenarioError
from stack.core.records import GeometryEstimate
from stack.core.vehicle import VehicleParams
from stack.yaml_files import read_yaml_file

FORMAT = 1
"""The calibration file's format version."""


@dataclass(frozen=True, slots=True)
class Calibration:
    """A calibration's result: the estimate of the lengths and the hitch sensor's bias, and the drive it came from."""

    estimate: GeometryEstimate
    """The lengths [m] and the sensor's bias [rad] with their standard deviations."""
    length: float = 0.0
    """The drive's distance [m] (0: not known)."""
    duration: float = 0.0
    """The drive's duration [s]."""


def to_yaml_dict(cal: Calibration, scenario: str, seed: int) -> dict[str, Any]:
    """The calibration file's content: the estimates under ``vehicle``, their sigmas, the sensor's bias."""
    g = cal.estimate
    return {"version": FORMAT,
            "vehicle": {"hitch_offset": round(g.hitch_offset, 5), "trailer_wheelbase": round(g.trailer_wheelbase, 5)},
            "sigma": {"hitch_offset": round(g.hitch_offset_std, 5), "trailer_wheelbase": round(g.trailer_wheelbase_std, 5),
                      "axle_distance": round(g.axle_std, 5), "hitch_bias_deg": round(math.degrees(g.hitch_bias_std), 5)},
            "hitch_bias_deg": round(math.degrees(g.hitch_bias), 5),
            "drive": {"scenario": scenario, "seed": seed, "length_m": round(cal.length, 1),
                      "duration_s": round(cal.duration, 1)}}


def read(path: str | Path) -> Calibration:
    """A calibration file written by ``stack-calibrate``; a :class:`ScenarioError` naming the file and the key when it
    is not one."""
    src = str(path)
    data = read_yaml_file(path, ScenarioError, "calibration")
    if not isinstance(data, dict):
        raise ScenarioError(src, "", "expected a mapping with vehicle, sigma and hitch_bias_deg (stack-calibrate "
                                     "writes one)")
    if data.get("version", FORMAT) != FORMAT:
        raise ScenarioError(src, "version", f"this stack reads calibration format {FORMAT}, got {data['version']!r}")

    def number(section: str | None, key: str, positive: bool = False) -> float:
        where = f"{section}.{key}" if section else key
        holder = data.get(section) if section else data
        value = holder.get(key) if isinstance(holder, dict) else None
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise ScenarioError(src, where, f"expected a number, got {value!r}; write the file with stack-calibrate")
        if positive and value <= 0.0:
            raise ScenarioError(src, where, f"a standard deviation must be > 0, got {value}")
        return float(value)

    drive_info = data.get("drive") if isinstance(data.get("drive"), dict) else {}
    lh, lt = number("vehicle", "hitch_offset"), number("vehicle", "trailer_wheelbase", True)
    bias = math.radians(number(None, "hitch_bias_deg"))
    lh_std, lt_std = number("sigma", "hitch_offset", True), number("sigma", "trailer_wheelbase", True)
    sigma = data.get("sigma") if isinstance(data.get("sigma"), dict) else {}
    # The two lengths' errors are correlated; a file without their sum's sigma gets the uncorrelated bound.
    axle = number("sigma", "axle_distance", True) if "axle_distance" in sigma else math.hypot(lh_std, lt_std)
    estimate = GeometryEstimate(lh, lt, bias, lh_std, lt_std, math.radians(number("sigma", "hitch_bias_deg", True)),
                                axle)
    return Calibration(estimate, float(drive_info.get("length_m", 0.0) or 0.0),
                       float(drive_info.get("duration_s", 0.0) or 0.0))


def observer_from(cal: Calibration, vehicle: VehicleParams, observer: ObserverConfig) -> ObserverConfig:
    """``observer`` started from ``cal``: the lengths' and the sensor bias's estimates and sigmas, geometry estimation
    on; ``vehicle`` (what the plan is made for) is what the estimates are errors of."""
    g = cal.estimate
    # The sum's spread beside the lengths' gives their correlation: a drive knows L_H + L_T far better than either.
    rho = (g.axle_std ** 2 - g.hitch_offset_std ** 2 - g.trailer_wheelbase_std ** 2) / \
        (2.0 * g.hitch_offset_std * g.trailer_wheelbase_std)
    return dataclasses.replace(observer, estimate_geometry=True, initial_length_correlation=min(max(rho, -1.0), 1.0),
                               initial_hitch_offset_error=g.hitch_offset - vehicle.hitch_offset,
                               initial_trailer_wheelbase_error=g.trailer_wheelbase - vehicle.trailer_wheelbase,
                               initial_hitch_bias=g.hitch_bias, initial_hitch_offset_std=g.hitch_offset_std,
                               initial_trailer_wheelbase_std=g.trailer_wheelbase_std,
                               initial_hitch_bias_std=g.hitch_bias_std)
