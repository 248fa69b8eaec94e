"""Field declarations: the one place defaults, units, ranges and file keys come from."""

from __future__ import annotations

import dataclasses
import math

import pytest

from stack.core.params import file_key, param


@dataclasses.dataclass(frozen=True, slots=True)
class _Inner:
    a: float = param(1.0, "a")


@dataclasses.dataclass(frozen=True, slots=True)
class _Demo:
    length: float = param(2.0, "a length [m]", lo=0.0, lo_open=True, hi=10.0)
    angle: float = param(30.0, "an angle", deg=True, lo=-90.0, hi=90.0)
    renamed: int = param(3, "with its own file key", key="count")
    inner: _Inner = param(_Inner(), "nested")


def test_degrees_are_declared_in_degrees_and_stored_in_radians():
    assert _Demo().angle == pytest.approx(math.radians(30.0))


def test_file_keys():
    keys = [file_key(f) for f in dataclasses.fields(_Demo)]
    assert keys == ["length", "angle_deg", "count", "inner"]


def test_metadata_carries_the_rules():
    meta = {f.name: f.metadata for f in dataclasses.fields(_Demo)}
    assert meta["length"]["lo"] == 0.0 and meta["length"]["lo_open"] and meta["length"]["hi"] == 10.0
    assert meta["length"]["doc"] == "a length [m]"
    assert meta["angle"]["deg"] and not meta["length"]["deg"]


def test_nested_dataclass_defaults_are_fresh_values():
    assert _Demo().inner == _Inner()


def test_mutable_defaults_are_refused():
    with pytest.raises(TypeError, match="mutable"):
        param([1, 2], "a list")
