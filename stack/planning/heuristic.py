"""Cost-to-go estimates for the trailer: an obstacle-aware 2-D distance and a pose lower bound.

The 2-D part is Dijkstra from the goal over the grid cells where the trailer axle can be (clearance of
at least :func:`prune_radius`, which no state the search accepts lacks), 8-connected, at the map's
resolution, computed once per goal. It knows walls and gaps that a Euclidean distance does not; the pose
bound knows the trailer's minimum turning radius, which the grid does not: the length of the shortest
reverse Dubins curve of the trailer when only reverse gear is allowed; else the length of the shortest
Reeds-Shepp path (forward and reverse) at the radius the goal connections turn at, which is an estimate
rather than a bound (both from OMPL, :mod:`~stack.planning.curve_length`). The search uses the maximum of
the two.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from dataclasses import field as dataclass_field

import numpy as np
from scipy import sparse
from scipy.sparse.csgraph import dijkstra

from stack.core.bounded_cache import BoundedCache
from stack.core.cells import cell_lookup
from stack.core.config import PlannerConfig
from stack.core.grid import DistanceField
from stack.core.vehicle import VehicleParams
from stack.planning.curve_length import CurveLength

_NEIGHBOURS = ((0, 1, 1.0), (1, 0, 1.0), (1, 1, np.sqrt(2.0)), (1, -1, np.sqrt(2.0)))


@dataclass(frozen=True, slots=True)
class Heuristic:
    """Cost-to-go of trailer poses towards one goal."""

    origin: tuple[float, float]
    """Lower-left corner of the grid [m]."""
    resolution: float
    """Cell size [m]."""
    cost2d: np.ndarray
    """``[ny, nx]`` obstacle-aware distance to the goal [m], inf where unreachable."""
    goal: tuple[float, float, float]
    """Goal trailer pose (x, y, yaw)."""
    pose_bound: CurveLength
    """The trailer's shortest path to the goal: Reeds-Shepp when both gears are allowed (at the goal connections'
    radius: an estimate), else Dubins, driven with the headings turned (the trailer only ever reverses)."""

    def __call__(self, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """Estimated remaining trailer travel [m] for poses ``xy[..., 2]``, ``yaw[...]``."""
        return np.maximum(cell_lookup(self.cost2d, self.origin, self.resolution, xy, np.inf), self.pose(xy, yaw))

    def pose(self, xy: np.ndarray, yaw: np.ndarray) -> np.ndarray:
        """The pose term alone (the 2-D term is the grid ``cost2d``, which compiled loops read themselves)."""
        gx, gy, gyaw = self.goal
        if self.pose_bound.both_directions:
            return self.pose_bound.lengths(xy[..., 0], xy[..., 1], yaw, self.goal)
        return self.pose_bound.lengths(xy[..., 0], xy[..., 1], yaw + np.pi, (gx, gy, gyaw + np.pi))


def trailer_inscribed_radius(p: VehicleParams) -> float:
    """The largest disc centred on the trailer axle inside the trailer body [m]."""
    return min(0.5 * p.trailer_width, p.trailer_rear, p.trailer_front)


def prune_radius(p: VehicleParams, cfg: PlannerConfig, resolution: float) -> float:
    """The axle clearance [m] below which the 2-D heuristic drops a cell of a distance field at ``resolution``.

    ``cfg.heuristic_clearance`` of the trailer's inscribed radius ``r`` about its axle, but never more than
    the field can promise at a state the search accepts. Such a state keeps the trailer body, and so that
    disc, ``safety_margin`` clear of the obstacles and the map edge: its axle is at least ``r + margin``
    from them. The heuristic reads the field at the centre of the axle's cell, up to ``resolution / sqrt 2``
    away, where the field is the distance to the nearest occupied cell centre (inside an obstacle or beyond
    the edge) less half a cell: at least ``r + margin - (1/2 + 1/sqrt 2) * resolution``.
    """
    r = trailer_inscribed_radius(p)
    grid_bound = r + cfg.safety_margin - (0.5 + math.sqrt(0.5)) * resolution
    return max(0.0, min(cfg.heuristic_clearance * r, grid_bound))


def grid_dijkstra(passable: np.ndarray, goal_cell: tuple[int, int], resolution: float) -> np.ndarray:
    """Shortest 8-connected path length [m] from every passable cell to ``goal_cell`` (iy, ix)."""
    ny, nx = passable.shape
    idx = np.arange(ny * nx).reshape(ny, nx)
    src, dst, w = [], [], []
    for dy, dx, c in _NEIGHBOURS:
        a = idx[0:ny - dy, max(0, -dx):nx - max(0, dx)]
        b = idx[dy:ny, max(0, dx):nx - max(0, -dx)]
        ok = passable.ravel()[a.ravel()] & passable.ravel()[b.ravel()]
        src.append(a.ravel()[ok])
        dst.append(b.ravel()[ok])
        w.append(np.full(int(ok.sum()), c * resolution))
    graph = sparse.csr_matrix((np.concatenate(w), (np.concatenate(src), np.concatenate(dst))), shape=(ny * nx,) * 2)
    dist = dijkstra(graph, directed=False, indices=goal_cell[0] * nx + goal_cell[1])
    return dist.reshape(ny, nx)


@dataclass(slots=True)
class CostToGoGrids:
    """2-D cost-to-go grids kept for the next search towards the same goal cell on the same distance field (a
    run's replans, a benchmark's grid of starts): Dijkstra over a shipped map takes 15-25 ms, more than a
    search from an easy start (measured)."""

    _built: BoundedCache = dataclass_field(default_factory=lambda: BoundedCache(4))

    def get(self, field: DistanceField, goal_cell: tuple[int, int], clearance: float) -> np.ndarray:
        """The grid of :func:`build_heuristic` for ``field`` (by identity: the cache holds it, so its id stays its
        own), the goal's ``(iy, ix)`` and the passability ``clearance``."""
        key = (id(field), goal_cell, clearance)
        return self._built.get(key, lambda: (field, _cost_grid(field, goal_cell, clearance)))[1]


def _cost_grid(field: DistanceField, goal_cell: tuple[int, int], clearance: float) -> np.ndarray:
    passable = field.distance >= clearance
    passable[goal_cell] = True  # the goal itself was checked exactly; the grid must not disown it
    cost = grid_dijkstra(passable, goal_cell, field.resolution)
    cost.setflags(write=False)
    return cost


def build_heuristic(field: DistanceField, goal_xy_yaw: tuple[float, float, float], clearance: float,
                    min_radius: float, reverse_only: bool, turn_radius: float | None = None,
                    grids: CostToGoGrids | None = None) -> Heuristic:
    """Dijkstra over cells with at least ``clearance`` to obstacles, seeded at the goal's cell (kept in ``grids``
    for the next search when given).

    With both gears (not ``reverse_only``) the pose term is the Reeds-Shepp length at ``turn_radius``
    (default ``min_radius``, where it is a lower bound). The search passes the radius its goal connections turn
    at, which makes it an overestimate in open space (the search is weighted anyway), about twice the
    steady-turn ``min_radius``: a trailer turns that tightly only once its hitch has settled into the turn,
    and at the tight radius the bound calls the poses in front of a bay, facing the wrong way, a few metres
    from the goal. On the 12 starts facing away from the bay of bench/planner.py (``three_point``) the
    median expansions went from 5068 (3 of 12 out of a 6000 budget) to 812 (none), measured.

    The cost is the eight-connected (octile) grid distance, which overestimates a straight line by up to
    1/cos(22.5 deg) - 1 = 8 %, plus up to a cell diagonal for the cell-centre evaluation. Scaling it down
    to a strict lower bound was measured to cost the search dearly: on the 12-start perpendicular grid of
    bench/planner.py the median expansions went from 105 to 472 (heuristic weights 2-5 did not recover
    it), so the search uses the octile distance as it is; the search is weighted (inflated) anyway.
    """
    gx, gy, _ = goal_xy_yaw
    ny, nx = field.distance.shape
    ix = int(np.clip(np.floor((gx - field.origin[0]) / field.resolution), 0, nx - 1))
    iy = int(np.clip(np.floor((gy - field.origin[1]) / field.resolution), 0, ny - 1))
    cost = (grids or CostToGoGrids()).get(field, (iy, ix), clearance)
    bound = CurveLength(min_radius, False) if reverse_only else CurveLength(turn_radius or min_radius, True)
    return Heuristic(field.origin, field.resolution, cost, goal_xy_yaw, bound)
