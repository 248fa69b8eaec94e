"""Defaults that scale with the rig: the planner's and the tracker's lengths, for a rig larger than a car's.

The defaults of :class:`~stack.core.config.PlannerConfig` and :class:`~stack.core.config.ControllerConfig` are
absolute lengths tuned on car-trailer rigs up to :data:`REFERENCE_REACH` from the front axle to the trailer axle.
For a truck or a semitrailer they are too fine: the search spends its budget on cells a tenth of the rig's length
(measured on a 3.5 m truck with an 8 m trailer reversing into a 12 m bay: 14,772 expansions and 5.7 s with the car's
cells and steps, 4,898 and 1.9 s with these, and a refinement of 14.7 s against 0.5 s). So unless
a scenario sets them, a rig longer than that scales them by ``scale = reach / REFERENCE_REACH``
(:func:`rig_scale`), each key as :data:`SCALED` says; a car-scale rig (``scale`` 1) keeps every default. The
resolved scenario writes the values they resolved to.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Callable

from stack.core.config import ControllerConfig, PlannerConfig
from stack.core.params import file_key
from stack.core.vehicle import VehicleParams

REFERENCE_REACH = 8.1
"""[m] Front axle to trailer axle of the largest rig the defaults are tuned on (the shipped car scenarios' rigs reach
6.7 m, the caravan preset 8.06 m)."""


def rig_scale(v: VehicleParams) -> float:
    """How much larger than a car-trailer rig ``v`` is: its straight reach (front axle to trailer axle) over
    :data:`REFERENCE_REACH`, at least 1."""
    return max(1.0, (v.wheelbase + v.hitch_offset + v.trailer_wheelbase) / REFERENCE_REACH)


def _discs(default: int, length: float, width: float, reference: float) -> int:
    """A body's disc count for the search's pre-check: the default's discs per aspect ratio (length over width)."""
    return max(default, math.ceil(default * (length / width) / reference - 1e-9))


_CAR_ASPECT = VehicleParams().car_length / VehicleParams().width
_TRAILER_ASPECT = VehicleParams().trailer_length / VehicleParams().trailer_width

Rule = Callable[[Any, float, VehicleParams], Any]
SCALED: dict[str, dict[str, Rule]] = {
    "planner": {
        "xy_resolution": lambda d, s, v: round(d * s * s, 3),  # a cell per the rig's area, not its length
        "step_length": lambda d, s, v: round(d * s * s, 3),  # a primitive per cell
        # With the step: as many samples per primitive (the search kernels' shape, compiled once for every rig), the
        # refinement's stages as many per primitive, and the plan sampled at the tracker's period (below), so that
        # the plant replays it exactly.
        "sample_dt": lambda d, s, v: round(d * s * s, 3),
        "shot_radius": lambda d, s, v: round(d * s, 3),
        "clearance_target": lambda d, s, v: round(d * s, 3),
        "car_discs": lambda d, s, v: _discs(d, v.car_length, v.width, _CAR_ASPECT),
        "trailer_discs": lambda d, s, v: _discs(d, v.trailer_length, v.trailer_width, _TRAILER_ASPECT),
    },
    "planner.refine": {
        # Room for the tracker below the jackknife guard: a semitrailer's dock plan at the 60 deg guard jackknifed
        # in closed loop. Cars keep 0: their fold angle (55.5 deg for the default rig) already bounds their plans,
        # and 5 deg less left three of 36 tight car plans unrefined (bench/planner.py, measured).
        "hitch_margin_deg": lambda d, s, v: max(d, math.radians(5.0)),
    },
    "controller": {
        # The control period with the plan's: the same horizon of stages then looks as far ahead in trailer travel
        # per primitive (a long trailer needs most of its length to correct an offset before a bay's mouth:
        # measured on the EU semitrailer in a bay 1.2 m wider than it, 4 m of travel collided, 6 m reached the
        # goal), and the problem keeps its size (its period is a parameter: nothing compiles).
        "dt": lambda d, s, v: round(d * s * s, 3),
    },
}
"""Per section, per key: the value a rig of ``scale`` s gets from the default ``d``. The planner's ``sample_dt`` and
the controller's ``dt`` go together (the plant runs at the controller's period and replays the plan exactly only at
its own): a scenario that sets one of them sets both, or neither is scaled."""


def scaled_defaults(vehicle: VehicleParams, planner: PlannerConfig, controller: ControllerConfig,
                    given: dict[str, dict]) -> tuple[PlannerConfig, ControllerConfig]:
    """``planner`` and ``controller`` with every key of :data:`SCALED` that the scenario left out (``given``: its
    raw ``planner`` and ``controller`` mappings) scaled for ``vehicle``."""
    s = rig_scale(vehicle)
    if s == 1.0:
        return planner, controller
    given = {k: dict(v) if isinstance(v, dict) else {} for k, v in given.items()}
    if "sample_dt" in given.get("planner", {}) or "dt" in given.get("controller", {}):  # the periods go together
        given.setdefault("planner", {})["sample_dt"] = given.setdefault("controller", {})["dt"] = True
    refine_given = given.get("planner", {}).get("refine")
    explicit = {"planner": given.get("planner", {}), "controller": given.get("controller", {}),
                "planner.refine": refine_given if isinstance(refine_given, dict) else {}}
    planner = _scaled(planner, SCALED["planner"], explicit["planner"], s, vehicle)
    planner = dataclasses.replace(planner, refine=_scaled(planner.refine, SCALED["planner.refine"],
                                                          explicit["planner.refine"], s, vehicle))
    return planner, _scaled(controller, SCALED["controller"], explicit["controller"], s, vehicle)


def _scaled(cfg, rules: dict[str, Rule], explicit: dict, s: float, vehicle: VehicleParams):
    """``cfg`` with each key of ``rules`` that is not in ``explicit`` (a file's mapping) scaled."""
    fields = {file_key(f): f for f in dataclasses.fields(cfg)}
    return dataclasses.replace(cfg, **{fields[key].name: rule(getattr(cfg, fields[key].name), s, vehicle)
                                       for key, rule in rules.items() if key not in explicit})
