"""Property-based: mutated scenario files give a valid run or exit 2 with a one-line message, never a traceback.

The default test run tries a few hundred mutations through the reader and a handful end to end; ``make
fuzz`` sets ``FUZZ_EXAMPLES`` (1000) and ``FUZZ_RUN=1`` so that every mutation goes through ``stack-run``.
"""

from __future__ import annotations

import copy
import io
import math
import os
from contextlib import redirect_stderr, redirect_stdout
from pathlib import Path

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from stack.cli import main
from stack.scenario import ScenarioError, load, parse, to_dict

ROOT = Path(__file__).resolve().parents[1]
BASE = to_dict(load(ROOT / "scenarios" / "parallel.yaml"))
EXAMPLES = int(os.environ.get("FUZZ_EXAMPLES", "300"))
RUN_EVERY = os.environ.get("FUZZ_RUN") == "1"


def _paths(node, prefix=()):
    """Every key path in the document, leaves and sections alike."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield prefix + (k,)
            yield from _paths(v, prefix + (k,))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield prefix + (i,)
            yield from _paths(v, prefix + (i,))


PATHS = sorted(_paths(BASE), key=str)
ODD_VALUES = st.one_of(
    st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=12), st.lists(st.floats(-50, 50), max_size=6), st.dictionaries(st.text(max_size=6),
                                                                                    st.integers(), max_size=3),
    st.sampled_from([0, -1, 1e-9, 1e9, "1.0", [], {}, [[0, 0], [1, 0]], "nan"]))


@st.composite
def mutated(draw):
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        path = draw(st.sampled_from(PATHS))
        parent = doc
        try:
            for k in path[:-1]:
                parent = parent[k]
            kind = draw(st.sampled_from(["replace", "delete", "scale", "unknown"]))
            key = path[-1]
            if kind == "delete" and isinstance(parent, (dict, list)):
                del parent[key]
            elif kind == "scale" and isinstance(parent[key], (int, float)) and not isinstance(parent[key], bool):
                parent[key] = parent[key] * draw(st.sampled_from([-1.0, 0.0, 0.5, 2.0, 100.0, 1e6]))
            elif kind == "unknown" and isinstance(parent, dict):
                parent[draw(st.text(min_size=1, max_size=8))] = 1
            else:
                parent[key] = draw(ODD_VALUES)
        except (KeyError, IndexError, TypeError):
            continue  # an earlier mutation removed or replaced this part
    return doc


def _check_message(text: str, source: str) -> None:
    lines = [ln for ln in text.strip().splitlines() if ln]
    assert lines and len(lines) <= 2, text
    assert "Traceback" not in text
    assert source in lines[0], text


@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow], derandomize=True)
@given(doc=mutated())
def test_reader_accepts_or_explains(doc):
    try:
        parse(doc, "fuzz.yaml", "fuzz")
    except ScenarioError as e:
        _check_message(str(e), "fuzz.yaml")
        assert e.key is not None


def _run_cli(doc, tmp: Path) -> tuple[int, str]:
    tmp.mkdir(parents=True, exist_ok=True)
    path = tmp / "fuzz.yaml"
    path.write_text(yaml.safe_dump(doc, allow_unicode=True), encoding="utf-8")
    out, err = io.StringIO(), io.StringIO()
    # The pipeline is the code under test, but a long valid run proves nothing more: cap the work.
    with redirect_stdout(out), redirect_stderr(err):
        code = main([str(path), "--out", str(tmp / "run")])
    return code, err.getvalue()


@pytest.mark.skipif(not RUN_EVERY, reason="end-to-end fuzzing runs under `make fuzz`")
@settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow,
                                                                        HealthCheck.function_scoped_fixture])
@given(doc=mutated())
def test_stack_run_never_tracebacks(doc, tmp_path_factory):
    tmp = tmp_path_factory.mktemp("fuzz")
    sim = doc.get("sim")
    limit = sim.get("time_limit") if isinstance(sim, dict) else None
    if isinstance(limit, (int, float)) and not isinstance(limit, bool) and math.isfinite(limit) and limit > 10:
        sim["time_limit"] = 10.0  # a long valid run exercises nothing a short one does not
    code, err = _run_cli(doc, tmp)
    assert code in (0, 2, 3), err
    if code == 2:
        _check_message(err.replace("error: ", ""), "fuzz.yaml")
    assert "Traceback" not in err


def test_a_few_mutations_end_to_end(tmp_path):
    """Always run: one valid file, one invalid value, one unknown key through stack-run itself."""
    valid = copy.deepcopy(BASE)
    valid["disturbances"]["steer_bias_deg"] = 0.5
    code, err = _run_cli(valid, tmp_path / "a")
    assert code == 0, err
    bad = copy.deepcopy(BASE)
    bad["vehicle"]["trailer_width"] = float("nan")
    code, err = _run_cli(bad, tmp_path / "b")
    assert code == 2 and "vehicle.trailer_width" in err and "Traceback" not in err
    unknown = copy.deepcopy(BASE)
    unknown["controller"]["horizn"] = 20
    code, err = _run_cli(unknown, tmp_path / "c")
    assert code == 2 and "controller.horizn" in err and "did you mean 'horizon'" in err
