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
from stack.planning.screen_kernel import screen_branches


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
    screen_args: tuple
    """Every argument of :func:`~stack.planning.screen_kernel.screen_branches` after the states, gathered once
    (a search screens thousands of times, and gathering them took a third of the call): among them each disc's
    ``need`` (its radius plus the margin) and ``side`` (how far it stands out beyond its body's side, less its
    radius) [m]."""

    @staticmethod
    def build(world: MapContext, cfg: PlannerConfig) -> "SafetyChecker":
        """The checks of the believed rig on ``world`` with the planner's margin and disc cover."""
        p = world.checker.params
        need = clearance_cap(p, cfg)
        if world.clearance.cap < need:
            raise ValueError(f"the map's clearance grid is capped at {world.clearance.cap:.2f} m; the planner "
                             f"needs {need:.2f} m (build the MapContext with planning.clearance_cap)")
        cover, grid = disc_cover(p, cfg.car_discs, cfg.trailer_discs), world.clearance
        need, side = cover.radii + cfg.safety_margin, cover.side_offsets(p) - cover.radii
        args = (world.hitch_bound, p.hitch_offset, p.trailer_wheelbase, cover.on_trailer, cover.offsets, need, side,
                grid.distance, grid.origin[0], grid.origin[1], grid.resolution, grid.slack)
        return SafetyChecker(world.checker, cfg.safety_margin, world.hitch_bound, cover, grid, args)

    def screen(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Per trajectory ``x[P, S, 4]``: ``(safe[P], clearance[P])``.

        ``safe``: every sample keeps the hitch, bodies and map apart (the discs vouch for most samples, the
        exact polygon test settles the rest). ``clearance``: an estimate of the smallest clearance of either
        body's sides [m], each disc's guaranteed gap plus how far the disc stands out beyond its body's side,
        optimistic by a little at the corners: a cost, not a veto.
        """
        x = np.asarray(x, dtype=float)
        ok, doubtful, clearance, exact = screen_branches(x, *self.screen_args)
        if exact:
            hit = np.zeros(doubtful.shape, dtype=bool)
            hit[doubtful] = self.footprint.collides(x[doubtful], self.margin)
            ok &= ~hit.any(axis=-1)
        return ok, clearance

    def safe(self, x: np.ndarray) -> np.ndarray:
        """Per trajectory ``x[P, S, 4]``: True when every sample keeps the hitch, bodies and map apart."""
        return self.screen(x)[0]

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
