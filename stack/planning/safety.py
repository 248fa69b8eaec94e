"""Hard safety checks on simulated motion: footprint collision, hitch limit and self-overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.footprint import DiscCover, disc_cover, fold_angle
from stack.core.kinematics import rk4_step
from stack.core.world import ExactClearanceGrid, FootprintChecker, exact_clearance_grid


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
    def build(footprint: FootprintChecker, margin: float) -> "SafetyChecker":
        p = footprint.params
        limit = min(p.max_hitch, fold_angle(p) - 1e-6)
        cover = disc_cover(p)
        cap = float(cover.radii.max()) + margin + footprint.world.resolution
        return SafetyChecker(footprint, margin, limit, cover, exact_clearance_grid(footprint.world, cap))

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

    def recheck(self, x: np.ndarray, u: np.ndarray, dt: float, substeps: int) -> bool:
        """Re-simulate every sample interval of a path at ``dt / substeps`` and check every point.

        ``x[N, 4]`` and the inputs ``u[N, 2]`` held over each interval.
        """
        p = self.footprint.params
        h = dt / substeps
        pts = [x[:-1]]
        cur = x[:-1].copy()
        for _ in range(substeps - 1):
            cur = rk4_step(cur, u[:-1], h, p)
            pts.append(cur)
        dense = np.concatenate(pts + [x[-1:]])
        return bool(self.safe(dense[None])[0]) and bool(self.footprint.clearance(dense).min() >= 0.0)
