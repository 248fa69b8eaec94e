"""Hard safety checks on simulated motion: footprint collision, hitch limit and self-overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.config import PlannerConfig
from stack.core.footprint import DiscCover, disc_cover
from stack.core.map_context import MapContext
from stack.core.rig import hold
from stack.core.vehicle import VehicleParams
from stack.core.world import ExactClearanceGrid, FootprintChecker


def clearance_cap(p: VehicleParams, cfg: PlannerConfig) -> float:
    """How far the map's exact clearance grid must measure for the search's disc pre-check [m]."""
    cover = disc_cover(p, cfg.car_discs, cfg.trailer_discs)
    return float(cover.radii.max()) + max(cfg.safety_margin, cfg.clearance_target) + 0.5


@dataclass(frozen=True, slots=True)
class SafetyChecker:
    """Decides whether trajectories are admissible; nothing here is a cost, everything is a veto.

    Three facts make it cheap without giving anything up: self-overlap depends on the hitch angle alone
    (so it folds into the hitch limit), discs covering the bodies against a conservative clearance grid
    clear most samples at once, and only the samples the discs cannot clear get the exact polygon test.
    """

    footprint: FootprintChecker
    """Exact body-versus-map checks."""
    margin: float
    """Required clearance of both bodies [m]."""
    hitch_limit: float
    """The smaller of max_hitch and the angle where the bodies touch [rad]."""
    cover: DiscCover
    """Discs covering both bodies."""
    grid: ExactClearanceGrid
    """Conservative clearance lookup."""

    @staticmethod
    def build(world: MapContext, cfg: PlannerConfig) -> "SafetyChecker":
        """The checks of the believed rig on ``world`` with the planner's margin and disc cover."""
        p = world.checker.params
        need = clearance_cap(p, cfg)
        if world.clearance.cap < need:
            raise ValueError(f"the map's clearance grid is capped at {world.clearance.cap:.2f} m; the planner "
                             f"needs {need:.2f} m (build the MapContext with planning.clearance_cap)")
        return SafetyChecker(world.checker, cfg.safety_margin, world.hitch_bound,
                             disc_cover(p, cfg.car_discs, cfg.trailer_discs), world.clearance)

    def safe(self, x: np.ndarray) -> np.ndarray:
        """Per trajectory ``x[P, S, 4]``: True when every sample keeps the hitch, bodies and map apart."""
        ok = np.all(np.abs(x[..., 2] - x[..., 3]) <= self.hitch_limit, axis=-1)
        if not ok.any():
            return ok
        sub = x[ok]  # [P', S, 4]
        p = self.footprint.params
        clear = self.grid.lower_bound(self.cover.centres(sub, p)) >= self.cover.radii + self.margin
        doubtful = ~np.all(clear, axis=-1)  # [P', S]: samples the discs cannot vouch for
        ok_sub = np.ones(len(sub), dtype=bool)
        if doubtful.any():
            hit = np.zeros(doubtful.shape, dtype=bool)
            hit[doubtful] = self.footprint.collides(sub[doubtful], self.margin)
            ok_sub = ~hit.any(axis=-1)
        ok[np.nonzero(ok)[0]] = ok_sub
        return ok

    def body_clearance(self, x: np.ndarray) -> np.ndarray:
        """Per trajectory ``x[P, S, 4]``: an estimate of the smallest clearance of either body's sides [m].

        Each disc's lower-bound gap plus how far the disc stands out beyond its body's side: the side clearance
        where a disc's closest point is on the side, optimistic by a little at the corners. A cost, not a veto.
        """
        p = self.footprint.params
        gap = self.grid.lower_bound(self.cover.centres(x, p)) - self.cover.radii + self.cover.side_offsets(p)
        return gap.min(axis=(-1, -2))

    def recheck(self, x: np.ndarray, u: np.ndarray, dt: float, substeps: int) -> bool:
        """Re-simulate every sample interval of a path at ``dt / substeps`` and check every point.

        ``x[N, 4]`` and the inputs ``u[N, 2]`` held over each interval.
        """
        p = self.footprint.params
        h = dt / substeps
        pts = [x[:-1]]
        cur = x[:-1].copy()
        for _ in range(substeps - 1):
            cur = hold(cur, u[:-1], h, p)
            pts.append(cur)
        dense = np.concatenate(pts + [x[-1:]])
        # safe() settles every sample the discs cannot vouch for with the exact footprint test at the margin
        # (>= 0), so no exact clearance is computed on top (it cost 50 ms a plan, measured).
        return bool(self.safe(dense[None])[0])
