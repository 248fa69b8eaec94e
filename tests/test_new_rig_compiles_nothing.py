"""Every compiled function takes the rig as an input: the code of any rig is the code of every other, so a rig never
seen before (an estimate, a truck, a gooseneck) loads what was compiled for another and compiles nothing."""

from __future__ import annotations

import dataclasses
import hashlib

import casadi as ca
import numpy as np
import pytest

from stack.control.nmpc import build_tracker_problem
from stack.core.config import ControllerConfig, RefineConfig
from stack.core.vehicle import VehicleParams
from stack.planning.drive_kernel import SearchKernels
from stack.planning.line_shot import LOOK_AHEADS
from stack.planning.primitives import holds_virtual_steer
from stack.planning.refinement_problem import RefinementSolvers, Shape

CAR = VehicleParams()
TRUCK = VehicleParams(wheelbase=3.9, hitch_offset=0.9, trailer_wheelbase=7.6, width=2.5, front_overhang=1.4,
                      rear_overhang=1.1, trailer_width=2.55, trailer_front=6.0, trailer_rear=1.8,
                      max_steer=np.radians(35.0), max_speed=1.2)
GOOSENECK = dataclasses.replace(CAR, hitch_offset=-0.3, trailer_wheelbase=4.5, trailer_front=2.5)


class RecordingCache:
    """What a :class:`stack.optim.compiled.CodeCache` is asked to compile, by name, as the hash it would key it by."""

    def __init__(self) -> None:
        self.graphs: dict[str, set[str]] = {}

    def _record(self, name: str, graph: str) -> None:
        self.graphs.setdefault(name, set()).add(hashlib.sha256(graph.encode()).hexdigest())

    def function(self, name: str, f: ca.Function) -> ca.Function:
        self._record(name, f.serialize())
        return f

    def nlpsol(self, name: str, plugin: str, nlp: dict, opts: dict) -> ca.Function:
        self._record(name, ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]]).serialize())
        return ca.nlpsol(name, plugin, nlp, {**opts, "expand": True})


def test_the_rigs_cover_both_reverse_laws():
    assert holds_virtual_steer(CAR) and not holds_virtual_steer(GOOSENECK)


def test_the_search_kernels_of_every_rig_are_one_code():
    cache = RecordingCache()
    for rig in (CAR, TRUCK, GOOSENECK):
        kernels = SearchKernels(cache)
        kernels.get(rig, 0.1, 10, 7)
        kernels.forward(rig, 0.1, 10, 7)
        kernels.line(rig, 0.1, len(LOOK_AHEADS))
    assert set(cache.graphs) == {"search_drive", "search_held", "search_steered", "search_forward", "search_line_shot"}
    assert all(len(hashes) == 1 for hashes in cache.graphs.values()), cache.graphs


def test_the_refinement_of_every_rig_and_period_is_one_problem():
    cache = RecordingCache()
    solvers = RefinementSolvers(cache)
    shape = Shape(RefineConfig(), 40)
    built = [solvers.get(rig, dt, shape) for rig in (CAR, TRUCK, GOOSENECK) for dt in (0.1, 0.2)]
    assert len(cache.graphs["refine"]) == 1
    assert len({id(b.solver) for b in built}) == 1  # one solver, built once
    assert built[2].vehicle == TRUCK and built[3].dt == 0.2


@pytest.mark.parametrize("solver", ["ipopt", "rti"])
def test_the_tracker_of_every_rig_is_one_problem(solver):
    cache = RecordingCache()
    cfg = ControllerConfig(horizon=6, solver=solver)
    for rig in (CAR, TRUCK, GOOSENECK):
        build_tracker_problem(rig, cfg, clearance=True, code=cache, moving_slots=2)
    assert cache.graphs and all(len(hashes) == 1 for hashes in cache.graphs.values()), cache.graphs
