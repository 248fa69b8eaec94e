"""Hard safety checks on simulated motion: footprint collision, hitch limit and self-overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from stack.core.footprint import self_overlap
from stack.core.kinematics import rk4_step
from stack.core.world import FootprintChecker


@dataclass(frozen=True, slots=True)
class SafetyChecker:
    """Decides whether trajectories are admissible; nothing here is a cost, everything is a veto."""

    footprint: FootprintChecker
    """Exact body-versus-map checks."""
    margin: float
    """Required clearance of both bodies [m]."""

    def safe(self, x: np.ndarray) -> np.ndarray:
        """Per trajectory ``x[P, S, 4]``: True when every sample keeps the hitch, bodies and map apart."""
        p = self.footprint.params
        hitch_ok = np.all(np.abs(x[..., 2] - x[..., 3]) <= p.max_hitch, axis=-1)
        ok = hitch_ok.copy()
        if ok.any():
            sub = x[ok]
            ok_sub = ~np.any(self_overlap(sub, p), axis=-1)
            ok_sub &= ~np.any(self.footprint.collides(sub, self.margin), axis=-1)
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
