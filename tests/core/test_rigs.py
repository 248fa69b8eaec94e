"""Rig presets: valid geometry, documented, and sources given."""

from __future__ import annotations

from pathlib import Path

import pytest

from stack.core.rigs import PRESETS

DOCS = (Path(__file__).resolve().parents[2] / "docs" / "scenarios.md").read_text()


@pytest.mark.parametrize("name", list(PRESETS))
def test_each_preset_is_a_rig_the_reader_accepts_and_is_documented(name):
    preset = PRESETS[name]
    v = preset.vehicle
    assert preset.name == name
    # A semitrailer's body reaches over the tractor ahead of its kingpin; every other stays behind its hitch.
    assert v.drawbar_gap > 0.0 and (v.trailer_front < v.trailer_wheelbase or v.fifth_wheel)
    assert -v.hitch_offset < v.wheelbase
    assert "estimate" in preset.sources  # every number sourced or marked as estimated
    assert f"`{name}`" in DOCS and f"{v.wheelbase}" in DOCS and f"{v.hitch_offset}" in DOCS


def test_the_presets_cover_three_hitch_kinds():
    offsets = {name: p.vehicle.hitch_offset for name, p in PRESETS.items()}
    assert offsets["compact_utility"] > PRESETS["compact_utility"].vehicle.rear_overhang  # a tow ball
    assert offsets["suv_caravan"] > PRESETS["suv_caravan"].vehicle.rear_overhang
    assert offsets["pickup_gooseneck"] < 0.0  # ahead of the rear axle, over the bed


def test_the_semitrailers_reach_over_their_tractors_and_meet_their_length_rules():
    eu, us = PRESETS["tractor_semitrailer_eu"].vehicle, PRESETS["daycab_53ft"].vehicle
    for v in (eu, us):
        assert v.fifth_wheel and v.trailer_front > v.trailer_wheelbase  # the body ahead of the kingpin
    kingpin_to_rear = eu.trailer_rear + eu.trailer_wheelbase
    overall = eu.front_overhang + eu.wheelbase + eu.hitch_offset + kingpin_to_rear
    assert abs(eu.trailer_length - 13.6) < 1e-9 and kingpin_to_rear <= 12.0 + 1e-9 and overall <= 16.5 + 1e-9
    front = eu.trailer_front - eu.trailer_wheelbase  # kingpin to the front wall
    # The EU front swing radius of 2.04 m: the rectangle's corners reach 2.046 m (the real body's are rounded).
    assert (front ** 2 + (0.5 * eu.trailer_width) ** 2) ** 0.5 <= 2.05
    assert abs(us.trailer_length - 16.15) < 1e-9 and us.trailer_width == 2.59
