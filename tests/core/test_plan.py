"""A plan says in one line whether it is the refined trajectory or the search path, and why."""

from __future__ import annotations

import dataclasses

import numpy as np

from stack.core.plan import ExploredTree, Plan, PlanStats, RefineStats
from stack.metrics import refine_metrics


def _plan(refine: RefineStats | None) -> Plan:
    tree = ExploredTree(np.zeros((0, 2, 2)), np.zeros((0, 2, 2)), np.zeros(0, dtype=bool))
    return Plan(np.arange(3) * 0.1, np.zeros((3, 4)), np.zeros((3, 2)), np.array([-1, -1, 0]), tree,
                PlanStats("synthetic", "found", 1, 1, 0.0), refine=refine)


def test_every_kind_of_plan_has_its_own_status_line_and_metrics_carry_it():
    refined = _plan(RefineStats(True, "refined", 0.2, 12))
    failed = _plan(RefineStats(False, "IPOPT: Infeasible_Problem_Detected; its last iterate closest: the trailer "
                                      "at stage 40 (t = 4.0 s), -0.020 m from the map", 0.5, 150))
    off = _plan(None)
    assert refined.refinement_status == "refined"
    assert failed.refinement_status.startswith("search path, NOT REFINED (IPOPT: Infeasible")
    assert "the trailer at stage 40" in failed.refinement_status
    assert off.refinement_status == "search path (refinement not asked for)"
    for plan in (refined, failed, off):
        assert refine_metrics(plan)["status"] == plan.refinement_status
    assert refine_metrics(dataclasses.replace(failed))["refined"] is False
