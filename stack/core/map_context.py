"""Everything derived from a scenario's map, built once and handed to planners, tracker, plant, metrics and sinks."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

from stack.core.footprint import hitch_limit
from stack.core.grid import DistanceField, OccupancyGrid, distance_field, inflate, rasterise
from stack.core.obstacle_index import ObstacleIndex
from stack.core.vehicle import VehicleParams
from stack.core.world import ExactClearanceGrid, FootprintChecker, World, exact_clearance_grid


@dataclass(frozen=True, slots=True)
class MapContext:
    """The map in every form a layer needs; nothing below the pipeline rasterises or measures the map again."""

    world: World
    """Bounds and obstacle polygons."""
    grid: OccupancyGrid
    """The binary occupancy map (cell occupied when its centre lies in an obstacle)."""
    inflated: OccupancyGrid
    """The paper's inflated map (by the larger half width of the two bodies)."""
    field: DistanceField
    """Signed distance field of ``grid``, the map edge counting as an obstacle."""
    clearance: ExactClearanceGrid
    """Exact distance at every cell centre, capped at ``clearance.cap``."""
    checker: FootprintChecker
    """Exact footprint checks of the believed rig (:meth:`checker_for` gives another rig's)."""
    obstacles: ObstacleIndex
    """The obstacles bucketed for the optimisers' exact clearance rows."""
    hitch_bound: float
    """The believed rig's hitch bound (:func:`stack.core.footprint.hitch_limit`), found once here: it scans the
    bodies' geometry, which took 11 ms, more than an easy search (measured)."""

    @staticmethod
    def build(world: World, vehicle: VehicleParams, clearance_cap: float) -> "MapContext":
        """Rasterise, inflate and measure ``world`` once; ``clearance_cap`` [m] bounds the exact grid's work."""
        grid = rasterise(world)
        return MapContext(world, grid, inflate(grid, vehicle.inflation_radius), distance_field(grid),
                          exact_clearance_grid(world, clearance_cap), FootprintChecker.build(world, vehicle),
                          ObstacleIndex.build(world), hitch_limit(vehicle))

    def checker_for(self, vehicle: VehicleParams) -> FootprintChecker:
        """The footprint checker of another rig on the same map (the obstacle set-up is shared, not rebuilt)."""
        return dataclasses.replace(self.checker, params=vehicle)
