"""The tunables added to the scenario (model error, the tracker's internals) are sweep axes like any other key."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path

from stack.scenario import load, parse
from stack.sweep.expand import expand
from stack.sweep.spec import load_sweep

DATA = Path(__file__).resolve().parent / "data"


def test_model_error_and_tracker_internals_can_be_swept(tmp_path):
    (tmp_path / "straight.yaml").write_text((DATA / "straight.yaml").read_text(encoding="utf-8"), encoding="utf-8")
    path = tmp_path / "sweep.yaml"
    path.write_text(textwrap.dedent("""
        scenario: straight.yaml
        combine: zip
        axes:
          disturbances.model_error.hitch_offset: [0.0, 0.05, 0.1]
          disturbances.model_error.steer_lag: [0.0, 0.1, 0.2]
          controller.clearance_sharpness: [25, 40, 60]
          controller.observer.bias_drift_deg: [0.25, 0.5, 1.0]
          controller.ipopt.mu_init: [0.001, 0.01, 0.1]
    """), encoding="utf-8")
    spec = load_sweep(path)
    scs = [parse(r.scenario_dict()) for r in expand(spec, load(spec.scenario))]
    assert [sc.disturbances.model_error.hitch_offset for sc in scs] == [0.0, 0.05, 0.1]
    assert [sc.disturbances.model_error.steer_lag for sc in scs] == [0.0, 0.1, 0.2]
    assert [sc.controller.clearance_sharpness for sc in scs] == [25, 40, 60]
    assert [round(math.degrees(sc.controller.observer.bias_drift), 9) for sc in scs] == [0.25, 0.5, 1.0]
    assert [sc.controller.ipopt.mu_init for sc in scs] == [0.001, 0.01, 0.1]
