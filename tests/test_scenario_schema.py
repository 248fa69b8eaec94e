"""The generated JSON Schema and docs reference: current, complete, and in agreement with the reader."""

from __future__ import annotations

import copy
import dataclasses
import json
import math
import re
import typing
from pathlib import Path

import jsonschema
import pytest
import yaml

from stack import scenario_schema
from stack.core.params import file_key
from stack.core.rigs import PRESETS
from stack.scenario import SECTIONS, TOP_KEYS, ScenarioError, load, parse

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "scenarios.md"
MINIMAL = yaml.safe_load((Path(__file__).resolve().parent / "data" / "minimal.yaml").read_text(encoding="utf-8"))


def _validator():
    return jsonschema.Draft202012Validator(scenario_schema.build_schema())


def _leaf_fields(cls, prefix=()):
    """(file-key path, field, type) of every non-dataclass field below ``cls``."""
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        path = prefix + (file_key(f),)
        if dataclasses.is_dataclass(hints[f.name]):
            yield from _leaf_fields(hints[f.name], path)
        else:
            yield path, f, hints[f.name]


LEAVES = [(section, *leaf) for section, cls in SECTIONS.items() for leaf in _leaf_fields(cls)]
RANGED = [(s, p, f, t) for s, p, f, t in LEAVES if t in (int, float) and
          (f.metadata.get("lo") is not None or f.metadata.get("hi") is not None)]


def test_shipped_schema_file_is_current():
    shipped = scenario_schema.SCHEMA_PATH.read_text(encoding="utf-8")
    assert shipped == scenario_schema.schema_text(), "run: python -m stack.scenario_schema"


def test_docs_reference_is_current():
    text = DOCS.read_text(encoding="utf-8")
    assert scenario_schema.render_docs(text) == text, "run: python -m stack.scenario_schema"


def test_check_mode_reports_current_files():
    assert scenario_schema.main(["--check"]) == 0


def test_schema_covers_every_top_level_key_and_section():
    schema = scenario_schema.build_schema()
    assert list(schema["properties"]) == list(TOP_KEYS)
    assert schema["additionalProperties"] is False
    for section, cls in SECTIONS.items():
        d = schema["$defs"][cls.__name__]
        extra = {"preset", "calibration"} if section == "vehicle" else set()  # the reader's keys that are no field
        assert set(d["properties"]) == {file_key(f) for f in dataclasses.fields(cls)} | extra, section
    assert schema["$defs"]["VehicleParams"]["properties"]["preset"]["enum"] == list(PRESETS)


def test_additional_properties_are_closed_everywhere():
    def walk(node, where):
        if isinstance(node, dict):
            if "properties" in node:
                assert node.get("additionalProperties") is False, where
            for k, v in node.items():
                walk(v, f"{where}/{k}")
        elif isinstance(node, list):
            for i, v in enumerate(node):
                walk(v, f"{where}/{i}")
    walk(scenario_schema.build_schema(), "#")


def test_every_field_has_a_description_and_its_default():
    schema = scenario_schema.build_schema()
    for section, path, f, typ in LEAVES:
        cls_name = SECTIONS[section].__name__
        node = schema["$defs"][cls_name]
        for k in path[:-1]:
            node = schema["$defs"][node["properties"][k]["$ref"].rsplit("/", 1)[1]]
        prop = node["properties"][path[-1]]
        assert prop["description"].startswith(f.metadata["doc"]), path
        default = math.degrees(f.default) if f.metadata.get("deg") else f.default
        if typ is float:
            assert prop["default"] == pytest.approx(default, abs=1e-9), path
        else:
            assert prop["default"] == default, path


def _with(data: dict, section: str, path: tuple, value) -> dict:
    out = copy.deepcopy(data)
    node = out.setdefault(section, {})
    for k in path[:-1]:
        node = node.setdefault(k, {})
    node[path[-1]] = value
    return out


def _outside(f, typ):
    """Values just beyond each declared bound, in file units."""
    m = f.metadata
    step = 1 if typ is int else 1e-6 * max(1.0, abs(m.get("lo") or 0), abs(m.get("hi") or 0))
    out = []
    if m.get("lo") is not None:
        out.append(m["lo"] if m.get("lo_open") else m["lo"] - step)
    if m.get("hi") is not None:
        out.append(m["hi"] + step)
    return out


@pytest.mark.parametrize("section, path, f, typ", RANGED, ids=[f"{s}.{'.'.join(p)}" for s, p, _, _ in RANGED])
def test_reader_and_schema_agree_on_every_range(section, path, f, typ):
    v = _validator()
    key = ".".join((section,) + path)
    for bad in _outside(f, typ):
        data = _with(MINIMAL, section, path, bad)
        with pytest.raises(ScenarioError) as err:
            parse(data, "mem.yaml")
        assert err.value.key == key, str(err.value)
        assert list(v.iter_errors(data)), f"schema accepts {key} = {bad}"
    m = f.metadata
    inside = [b for b in (m.get("hi"), None if m.get("lo_open") else m.get("lo")) if b is not None]
    for ok in inside:
        assert not list(v.iter_errors(_with(MINIMAL, section, path, ok))), f"schema rejects {key} = {ok}"


CHOICES = [x for x in LEAVES if x[3] is str and x[2].metadata.get("choices")]


@pytest.mark.parametrize("section, path, f, typ", CHOICES, ids=[f"{s}.{'.'.join(p)}" for s, p, _, _ in CHOICES])
def test_reader_and_schema_agree_on_choices(section, path, f, typ):
    data = _with(MINIMAL, section, path, "no-such-choice")
    with pytest.raises(ScenarioError):
        parse(data, "mem.yaml")
    assert list(_validator().iter_errors(data))


@pytest.mark.parametrize("resolution, ok", [(0.0099, False), (0.01, True), (1.0, True), (1.01, False)])
def test_reader_and_schema_agree_on_the_map_resolution(resolution, ok):
    data = copy.deepcopy(MINIMAL)
    data["map"]["resolution"] = resolution
    assert (not list(_validator().iter_errors(data))) is ok
    if ok:
        parse(data, "mem.yaml")
    else:
        with pytest.raises(ScenarioError, match="map.resolution"):
            parse(data, "mem.yaml")


def test_obstacle_shapes_in_the_schema():
    v = _validator()

    def with_obstacle(o):
        d = copy.deepcopy(MINIMAL)
        d["map"]["obstacles"] = [o]
        return d
    assert not list(v.iter_errors(with_obstacle({"box": [0, 5, 2, 1, 30]})))
    assert not list(v.iter_errors(with_obstacle({"polygon": [[0, 4], [1, 4], [0, 5]]})))
    for bad in ({"box": [0, 5, 2, 1]}, {"box": [0, 5, 2, 1, 30, 0]}, {"box": [0, 5, -2, 1, 0]},
                {"polygon": [[0, 4], [1, 4]]}, {"polygon": [[0, 4, 1], [1, 4], [0, 5]]},
                {"box": [0, 5, 2, 1, 0], "polygon": [[0, 4], [1, 4], [0, 5]]}, {"circle": [0, 0, 1]}):
        assert list(v.iter_errors(with_obstacle(bad))), bad


def test_docs_list_every_key():
    text = DOCS.read_text(encoding="utf-8")
    for section, path, _, _ in LEAVES:
        assert f"`{'.'.join(path)}`" in text, (section, path)
    for section in SECTIONS:
        assert f"### `{section}`" in text


def test_docs_example_is_a_valid_scenario(tmp_path):
    text = DOCS.read_text(encoding="utf-8")
    example = re.search(r"## Example.*?```yaml\n(.*?)```", text, re.S).group(1)
    _validator().validate(yaml.safe_load(example))
    (tmp_path / "example.yaml").write_text(example, encoding="utf-8")
    sc = load(tmp_path / "example.yaml")
    assert sc.name == "perpendicular" and sc.vehicle.max_steer == pytest.approx(math.radians(42.97))


def test_schema_file_is_plain_json():
    assert json.loads(scenario_schema.SCHEMA_PATH.read_text(encoding="utf-8")) == scenario_schema.build_schema()


def test_docs_error_examples_are_what_the_reader_says():
    # Each example line is "error: <file>: <message>", possibly shortened with a trailing "...".
    text = DOCS.read_text(encoding="utf-8")
    block = re.search(r"## Errors.*?```text\n(.*?)```", text, re.S).group(1)
    lines = [ln for ln in block.splitlines() if ln.strip()]
    assert len(lines) >= 10
    for line in lines:
        assert line.startswith("error: ")
        shown = line[len("error: "):]
        path = shown.split(": ", 1)[0]
        with pytest.raises(ScenarioError) as err:
            load(ROOT / path)
        actual = str(err.value).replace(str(ROOT / path), path)
        if shown.endswith("..."):
            assert actual.startswith(shown[:-3]), line
        else:
            assert actual == shown, line
