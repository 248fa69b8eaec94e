"""Rig presets: the geometry of a few common car-trailer pairs, for ``vehicle: {preset: NAME}``.

Each preset sets the geometry (lengths and widths) only; the limits (steer, virtual steer, hitch, rates, speed)
stay :class:`~stack.core.vehicle.VehicleParams`' defaults, the paper's, because no data sheet gives them in this
model's terms. Explicit keys in the scenario override a preset's values. Where a data sheet gives a number it is
cited; every other number is marked as an estimate with how it was derived. A tandem axle is modelled by one
axle at the pair's centre (the kinematic model's effective axle).
"""

from __future__ import annotations

from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

from stack.core.vehicle import VehicleParams


@dataclass(frozen=True, slots=True)
class RigPreset:
    """A named rig geometry with where its numbers come from."""

    name: str
    """The name a scenario gives under ``vehicle.preset``."""
    summary: str
    """One line: the car and the trailer."""
    vehicle: VehicleParams
    """The rig: the preset's geometry, every other key at its default."""
    sources: str
    """Where each number comes from (data sheet, model and year) or how it was estimated."""


COMPACT_UTILITY = RigPreset(
    name="compact_utility",
    summary="a compact hatchback (VW Golf 8, 2019) with a 2.0 x 1.2 m single-axle box trailer on a tow ball",
    vehicle=VehicleParams(wheelbase=2.636, hitch_offset=0.86, trailer_wheelbase=2.2, width=1.789,
                          front_overhang=0.89, rear_overhang=0.758, trailer_width=1.5, trailer_front=1.0,
                          trailer_rear=1.0),
    sources="Car: Volkswagen press release for the Golf 8 (volkswagen-newsroom.com, 'Der neue Golf', 2019): "
            "length 4.284 m, width 1.789 m, wheelbase 2.636 m. The split of the 1.648 m of overhang (front 0.89, "
            "rear 0.758) is an estimate (a transverse-engine hatchback carries more ahead of its front axle). "
            "Hitch: an estimate, the tow ball 0.1 m behind the rear bumper (0.758 + 0.1). Trailer: an estimate "
            "for a common 2.0 x 1.2 m box trailer: box 2.0 m long with the axle at its middle (front and rear "
            "1.0 m), 1.5 m over its mudguards (box trailers are 1.2-1.8 m wide, kingkongtrailers.com.au), a "
            "1.2 m drawbar from the coupling to the box (trailer_wheelbase 1.0 + 1.2).",
)

SUV_CARAVAN = RigPreset(
    name="suv_caravan",
    summary="a compact SUV (VW Tiguan 2, 2016) with a 5.8 m single-axle touring caravan on a tow ball",
    vehicle=VehicleParams(wheelbase=2.681, hitch_offset=0.975, trailer_wheelbase=4.4, width=1.839,
                          front_overhang=0.93, rear_overhang=0.875, trailer_width=2.3, trailer_front=3.2,
                          trailer_rear=2.6),
    sources="Car: the second Tiguan's launch figures (completecar.ie, 'All-new Tiguan revealed', 2015): length "
            "4.486 m, width 1.839 m, wheelbase 2.681-2.682 m. The split of the 1.805 m of overhang (front 0.93, "
            "rear 0.875) is an estimate. Hitch: an estimate, the ball 0.1 m behind the bumper. Caravan: a 19 ft "
            "(5.8 m) body, the size the Caravan Industry Association of Australia uses as its example "
            "(nobettertime.com.au, 'Understanding caravan dimensions'); 2.3 m wide (an estimate: European "
            "tourers are 2.2-2.5 m, within the 2.55 m UK limit, towing-solutions.co.uk); the axle 55 % of the "
            "body behind its front face (front 3.2 m, rear 2.6 m, an estimate of where single-axle tourers sit "
            "theirs, just behind the middle for nose weight) and a 1.2 m A-frame from the coupling to the body "
            "(an estimate; trailer_wheelbase 3.2 + 1.2).",
)

PICKUP_GOOSENECK = RigPreset(
    name="pickup_gooseneck",
    summary="a heavy-duty pickup (Ford F-250 Super Duty crew cab, short bed, 2020) with a 20 ft gooseneck "
            "flatbed, its ball 2 in ahead of the rear axle",
    vehicle=VehicleParams(wheelbase=4.059, hitch_offset=-0.05, trailer_wheelbase=6.6, width=2.03,
                          front_overhang=0.95, rear_overhang=1.34, trailer_width=2.59, trailer_front=4.3,
                          trailer_rear=1.8),
    sources="Truck: the 2020 F-250 Super Duty's crew cab short bed has a 159.8 in (4.059 m) wheelbase "
            "(mycars-usa.com specifications of the Super Duty IV facelift 2020) and is about 250 in (6.35 m) "
            "long (autocarglimpse.com, 'Ford F250 dimensions'); its body width 80 in (2.03 m) is the earlier "
            "crew cab's 79.9 in (Ford F-Series Super Duty, 2001 figures) rounded, an estimate, and the split of "
            "the 2.29 m of overhang (front 0.95, rear 1.34) an estimate. Hitch: the ball 1-2 in ahead of the "
            "rear axle's centre line, the placement hitch makers suggest for cab clearance (engineerfix.com, "
            "'Where should a gooseneck hitch be placed'): -0.05 m. Trailer: a 20 ft (6.1 m) deck, the shortest "
            "common gooseneck flatbed (engineerfix.com, 'How long is a gooseneck trailer'), 102 in (2.59 m) "
            "wide, the standard width (semitrailer.by); the tandem axles' centre 1.8 m ahead of the deck's rear "
            "and a 2.3 m neck from the ball to the deck's front face are estimates (trailer_wheelbase 2.3 + 4.3). "
            "The neck over the bed is not part of the body (see docs/scenarios.md, 'Couplings over the car').",
)

TRACTOR_SEMITRAILER_EU = RigPreset(
    name="tractor_semitrailer_eu",
    summary="a 4x2 cab-over tractor (Mercedes-Benz Actros 1845 LS class) with a 13.6 m tri-axle semitrailer on a "
            "fifth wheel, 16.5 m over all",
    vehicle=VehicleParams(wheelbase=3.7, hitch_offset=-0.6, trailer_wheelbase=7.7, width=2.5, front_overhang=1.4,
                          rear_overhang=0.9, trailer_width=2.55, trailer_front=9.3, trailer_rear=4.3,
                          coupling="fifth_wheel", cab_back=2.8),
    sources="Limits: EU Directive 96/53/EC (as amended by 2015/719) gives an articulated vehicle at most 16.50 m, "
            "2.55 m of width, 12.00 m from the kingpin to the semitrailer's rear and a 2.04 m front swing radius "
            "about the kingpin. Semitrailer: the standard 13.6 m body at the 2.55 m width; the kingpin 1.6 m behind "
            "its front wall (derived: the 2.04 m swing radius over half of 2.55 m allows at most 1.59 m), so 12.0 m "
            "from the kingpin to the rear; the tri-axle group's centre 7.7 m behind the kingpin (an estimate, a rear "
            "overhang of 4.3 m behind the middle axle as on common curtainsiders), so trailer_front 9.3, "
            "trailer_rear 4.3. Tractor: 3.70 m, the common wheelbase of 4x2 long-haul tractors such as the Actros "
            "1845 LS (an estimate from its class); 2.5 m wide; the fifth wheel 0.6 m ahead of the rear axle (an "
            "estimate of the usual lead of a 4x2 tractor's fifth wheel); front overhang 1.4 m (an estimate, which "
            "makes the combination exactly 16.5 m), rear overhang 0.9 m (an estimate); the back of the cab 2.3 m "
            "behind the front bumper (an estimate for a long-haul cab-over), so cab_back 3.7 + 1.4 - 2.3 = 2.8 m, "
            "0.6 m ahead of the trailer's front wall with the rig straight.",
)

DAYCAB_53FT = RigPreset(
    name="daycab_53ft",
    summary="a US 6x4 day cab (a 116 in BBC conventional) with a 53 ft dry van on a fifth wheel, its tandem set "
            "for a 40 ft kingpin-to-rear-axle",
    vehicle=VehicleParams(wheelbase=4.6, hitch_offset=-0.3, trailer_wheelbase=11.6, width=2.5, front_overhang=1.0,
                          rear_overhang=1.0, trailer_width=2.59, trailer_front=12.5, trailer_rear=3.65,
                          coupling="fifth_wheel", cab_back=2.65),
    sources="Trailer: the 53 ft (16.15 m) van at the 102 in (2.59 m) width federal law allows on the national network "
            "(Surface Transportation Assistance Act, 1982); the kingpin at the usual 36 in (0.91 m) behind the front "
            "wall; the tandem slid so that the kingpin to its rear axle is 40 ft (12.19 m), California's limit for a "
            "53 ft trailer, and its centre half a 49 in spread ahead of that (an estimate of the spread), 11.6 m "
            "behind the kingpin: trailer_front 0.91 + 11.6 = 12.5 m (rounded), trailer_rear 16.15 - 12.5 = 3.65 m. "
            "Tractor: a 116 in (2.95 m) bumper-to-back-of-cab day cab, as Freightliner's Cascadia 116; a 4.6 m "
            "wheelbase from the steer axle to the tandem's centre (an estimate for a day cab); the front bumper 1.0 "
            "m ahead of the steer axle and the frame 1.0 m behind the tandem's centre (estimates); 2.5 m wide (an "
            "estimate of the cab's width); the fifth wheel 12 in (0.3 m) ahead of the tandem's centre (an estimate "
            "of the usual setting): cab_back 4.6 + 1.0 - 2.95 = 2.65 m.",
)

PRESETS: Mapping[str, RigPreset] = MappingProxyType({p.name: p for p in (COMPACT_UTILITY, SUV_CARAVAN,
                                                                         PICKUP_GOOSENECK, TRACTOR_SEMITRAILER_EU,
                                                                         DAYCAB_53FT)})
"""Every preset by name (read only)."""
