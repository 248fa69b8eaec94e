"""Geometry and limits of the car-trailer rig (paper Table I, defaults from Table V)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from stack.core.params import param


@dataclass(frozen=True, slots=True)
class VehicleParams:
    """A car with one trailer hitched behind, on or ahead of its rear axle. SI units, radians."""

    wheelbase: float = param(2.896, "L: front axle to rear axle [m]", lo=0.0, lo_open=True, hi=20.0)
    hitch_offset: float = param(1.159, "L_H: rear axle centre to hitch joint, positive behind the axle (a tow ball), "
                                "0 on it, negative ahead of it (a gooseneck or fifth wheel in a bed) [m]",
                                lo=-10.0, hi=10.0)
    trailer_wheelbase: float = param(2.693, "L_T: hitch joint to trailer axle centre [m]",
                                     lo=0.0, lo_open=True, hi=30.0)
    width: float = param(1.9, "car body width [m]", lo=0.0, lo_open=True, hi=5.0)
    front_overhang: float = param(0.9, "front axle to front bumper [m]", lo=0.0, hi=10.0)
    rear_overhang: float = param(1.0, "rear axle to rear bumper [m]", lo=0.0, hi=10.0)
    trailer_width: float = param(2.0, "trailer body width [m]", lo=0.0, lo_open=True, hi=5.0)
    trailer_front: float = param(2.0, "trailer axle to the front face of the trailer body [m] (< trailer_wheelbase)",
                                 lo=0.0, hi=30.0)
    trailer_rear: float = param(1.0, "trailer axle to the rear face of the trailer body [m]", lo=0.0, hi=30.0)
    max_steer: float = param(math.degrees(0.75), "|delta_f| limit (paper: 0.75 rad)", lo=0.0, lo_open=True, hi=80.0,
                             deg=True)
    max_virtual_steer: float = param(math.degrees(0.5), "|delta_T| limit, the paper's delta_T,ub2 (0.5 rad)",
                                     lo=0.0, lo_open=True, hi=80.0, deg=True)
    max_hitch: float = param(60.0, "jackknife guard on |psi1 - psi2|", lo=0.0, lo_open=True, hi=170.0, deg=True)
    max_steer_rate: float = param(35.0, "|d delta_f / dt| actuator limit [deg/s]", lo=0.0, lo_open=True, hi=1000.0,
                                  deg=True)
    max_speed: float = param(1.5, "|v_r| actuator limit [m/s]", lo=0.0, lo_open=True, hi=20.0)
    coupling: str = param("ball", "'ball': a tow ball or pintle, the trailer's body wholly behind the car's rear bumper; "
                                  "'fifth_wheel': a fifth wheel or gooseneck whose trailer body reaches over the "
                                  "towing vehicle's chassis behind its cab (cab_back)", choices=("ball", "fifth_wheel"))
    cab_back: float = param(0.0, "with a fifth wheel: rear axle centre to the back of the cab, positive ahead of the "
                                 "axle [m]; the trailer body may reach over the chassis behind it", lo=-10.0, hi=20.0)

    @property
    def car_length(self) -> float:
        """Bumper to bumper [m]."""
        return self.rear_overhang + self.wheelbase + self.front_overhang

    @property
    def trailer_length(self) -> float:
        """Rear face to front face of the trailer body [m]."""
        return self.trailer_rear + self.trailer_front

    @property
    def inflation_radius(self) -> float:
        """The paper's map inflation: the larger of the two half widths [m]."""
        return 0.5 * max(self.width, self.trailer_width)

    @property
    def fifth_wheel(self) -> bool:
        """Whether the trailer's body may reach over the chassis behind the cab (``coupling: fifth_wheel``)."""
        return self.coupling == "fifth_wheel"

    @property
    def drawbar_gap(self) -> float:
        """Straight rig: from what the trailer body must stay behind (the car's rear bumper, or with a fifth wheel
        the back of its cab) back to the trailer body's front face [m] (< 0: they overlap).

        With a ball behind the bumper the gap is at least the hitch-to-body distance; with a coupling over the
        car (``L_H < rear_overhang``, a gooseneck over a bed) the trailer's front reaches over the car from the
        hitch, and the body (the part at the car body's height, its deck) must still start behind the bumper. A
        semitrailer on a fifth wheel reaches over the chassis to just behind the cab.
        """
        front = self.hitch_offset + self.trailer_wheelbase - self.trailer_front  # behind the rear axle
        return front + self.cab_back if self.fifth_wheel else front - self.rear_overhang
