"""Scenario files (format v1): the only YAML reader. Validates every key and fills in defaults.

The sections ``vehicle``, ``start``, ``goal``, ``planner`` (and the later ones) map one to one onto frozen
dataclasses in :mod:`stack.core`; their field declarations (:func:`stack.core.params.param`) drive the
validation, the resolved-scenario writer and the JSON Schema, so the three cannot drift apart.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from stack.core.config import (MOVED_KEYS, ControllerConfig, DisturbanceConfig, Goal, PlannerConfig, SafetyConfig,
                               SensorsConfig, SimConfig, StartPose)
from stack.core.errors import ScenarioError
from stack.rig_defaults import scaled_defaults
from stack.core.footprint import trailer_polygon
from stack.core.geometry import box_polygon, is_convex
from stack.core.grid import MAX_CELLS
from stack.core.kinematics import state_from_trailer
from stack.core.moving import MovingObstacle, moving_clearances
from stack.core.occupancy_image import (MODES, blocked_pixels, image_frame, image_polygons, occupancy_values,
                                        pixel_rectangles)
from stack.core.params import file_key
from stack.core.rig import actual_vehicle
from stack.core.rigs import PRESETS
from stack.core.vehicle import VehicleParams
from stack.core.world import FootprintChecker, World
from stack.map_image import MapImageError, read_channels
from stack.calibration_file import observer_from, read as read_calibration
from stack.yaml_files import read_yaml_file

FORMAT_VERSION = 1
MAP_RESOLUTION = (0.01, 1.0)
"""Allowed occupancy-grid cell sizes [m]."""
MAX_COORDINATE = 1e5
"""|coordinate| limit in the map [m]: beyond it float rounding would eat centimetre geometry."""
MAX_MOVING = 16
"""Moving obstacles per scenario (the tracker carries a constraint term for each of their discs)."""


@dataclass(frozen=True, slots=True)
class Obstacle:
    """An obstacle as written in the file: an oriented box or a convex polygon."""

    kind: str
    """'box' or 'polygon'."""
    values: tuple
    """box: (cx, cy, length, width, yaw_deg); polygon: ((x, y), ...)."""

    def polygon(self) -> np.ndarray:
        """Vertices ``[n, 2]``."""
        if self.kind == "box":
            cx, cy, length, width, yaw_deg = self.values
            return box_polygon(cx, cy, length, width, math.radians(yaw_deg))
        return np.array(self.values, dtype=float)


@dataclass(frozen=True, slots=True)
class MovingSpec:
    """A moving obstacle as written in the file: a box or convex polygon in its own frame, and its trajectory."""

    name: str
    """Its name (``moving N`` by default, N its place in the list)."""
    kind: str
    """'box' or 'polygon'."""
    shape: tuple
    """box: (length, width) centred on its frame; polygon: ((x, y), ...) in its frame."""
    trajectory: tuple[tuple[float, float, float, float], ...]
    """Rows (t, x, y, yaw_deg), times strictly increasing."""
    delay: float = 0.0
    """Added to every trajectory time [s] (a sweep moves a crossing in time with this one number)."""

    def obstacle(self) -> MovingObstacle:
        """The obstacle as geometry."""
        outline = box_polygon(0.0, 0.0, *self.shape, 0.0) if self.kind == "box" else np.array(self.shape)
        rows = [(t + self.delay, x, y, math.radians(yaw)) for t, x, y, yaw in self.trajectory]
        return MovingObstacle.build(self.name, outline, rows)


@dataclass(frozen=True, slots=True)
class MapImage:
    """A ROS map_server image map, its keys with nav2's meaning, and the pixels it blocks."""

    image: str
    """Absolute path of the image file."""
    resolution: float
    """Pixel size [m]; the occupancy grid's cell too."""
    origin: tuple[float, float, float]
    """Map pose (x [m], y [m], yaw [rad]) of the lower-left pixel's lower-left corner."""
    negate: bool
    """Whether dark pixels are free and light ones occupied."""
    occupied_thresh: float
    """Pixels with occupancy probability above this are occupied."""
    free_thresh: float
    """Pixels with occupancy probability below this are free."""
    mode: str
    """'trinary', 'scale' or 'raw', as nav2 reads the pixels."""
    size: tuple[int, int]
    """(width, height) [pixels]."""
    blocked: tuple[tuple[int, int, int, int], ...]
    """Pixels that are not free (occupied or unknown), as rectangles (ix0, iy0, ix1, iy1) counted from the
    lower-left pixel (:func:`stack.core.occupancy_image.pixel_rectangles`)."""

    def polygons(self) -> list[np.ndarray]:
        """The blocked pixels as map polygons, with what a rotated image leaves uncovered."""
        ny_nx = (self.size[1], self.size[0])
        mask = np.zeros(ny_nx, dtype=bool)
        for ix0, iy0, ix1, iy1 in self.blocked:
            mask[iy0:iy1, ix0:ix1] = True
        return image_polygons(mask, self.origin, self.resolution)[1]


@dataclass(frozen=True, slots=True)
class MapSpec:
    """The ``map`` section."""

    bounds: tuple[float, float, float, float]
    """(x_min, y_min, x_max, y_max) [m]; an image map's are the image's extent."""
    resolution: float
    """Occupancy-grid cell [m]."""
    obstacles: tuple[Obstacle, ...]
    """Obstacles in file order (on top of the image, if there is one)."""
    moving: tuple[MovingSpec, ...] = ()
    """Moving obstacles in file order."""
    image: MapImage | None = None
    """The map_server image the map starts from, or None for bounds and obstacles alone."""

    def polygons(self) -> list[np.ndarray]:
        """Every obstacle as a polygon: the image's blocked pixels first, then the listed obstacles."""
        own = [o.polygon() for o in self.obstacles]
        return own if self.image is None else self.image.polygons() + own


@dataclass(frozen=True, slots=True)
class Scenario:
    """A fully resolved scenario: every default filled in, every value checked."""

    name: str
    """Scenario name (defaults to the file stem)."""
    vehicle: VehicleParams
    """The rig."""
    map: MapSpec
    """The map as written."""
    start: StartPose
    """Start pose of the trailer and hitch angle."""
    goal: Goal
    """Goal pose of the trailer and its tolerance."""
    planner: PlannerConfig
    """Planner choice and tunables."""
    controller: ControllerConfig
    """NMPC tracker tunables."""
    disturbances: DisturbanceConfig
    """Injected disturbances."""
    sim: SimConfig
    """Plant settings."""
    safety: SafetyConfig = SafetyConfig()
    """The safety layer beside the tracker."""
    sensors: SensorsConfig = SensorsConfig()
    """What the rig measures and how well."""
    source: str = "<memory>"
    """Where it was read from."""

    @property
    def world(self) -> World:
        """The map as geometry."""
        return World.build(self.map.bounds, self.map.polygons(), self.map.resolution,
                           tuple(m.obstacle() for m in self.map.moving))

    def start_state(self) -> np.ndarray:
        """The car state ``(x_r, y_r, psi1, psi2)`` of the start pose."""
        s = self.start
        return state_from_trailer(s.x, s.y, s.yaw, s.hitch, self.vehicle)


SECTIONS: dict[str, type] = {"vehicle": VehicleParams, "start": StartPose, "goal": Goal, "planner": PlannerConfig,
                             "controller": ControllerConfig, "disturbances": DisturbanceConfig, "sim": SimConfig,
                             "safety": SafetyConfig, "sensors": SensorsConfig}
TOP_KEYS = ("version", "name", "vehicle", "map", "start", "goal", "planner", "controller", "disturbances", "sim",
            "safety", "sensors")
MAP_KEYS = ("bounds", "resolution", "obstacles", "moving")
"""The ``map`` keys of a map drawn from bounds and obstacles."""
MIN_BOX_SIDE = 0.001
"""[m] A box's shortest side: a thinner one has no edge length the clearance tests can divide by (found by fuzzing)."""
IMAGE_KEYS = ("image", "resolution", "origin", "negate", "occupied_thresh", "free_thresh", "mode")
"""ROS map_server's map keys, with nav2's meaning (``map: {ros_yaml: FILE}`` reads them from FILE)."""


def _suggest(key: str, allowed) -> str:
    close = difflib.get_close_matches(key, list(allowed), n=1)
    return f" (did you mean '{close[0]}'?)" if close else ""


class _Reader:
    """Walks the parsed YAML, checking as it goes, with the file name for messages."""

    error: type[ScenarioError] = ScenarioError
    """What :meth:`fail` raises (the sweep reader raises its own subclass)."""

    def __init__(self, source: str, base_dir: Path | None = None):
        self.source = source
        self.base_dir = base_dir
        """Where relative paths in the file start (the file's folder; None: the working directory)."""
        self.calibration: Path | None = None
        """``vehicle.calibration``, the calibration file the observer starts from, once read."""

    def fail(self, key: str, message: str):
        raise self.error(self.source, key, message)

    def mapping(self, value: Any, key: str, allowed) -> dict:
        if value is None:
            return {}
        if not isinstance(value, dict):
            self.fail(key, f"expected a mapping of keys, got {type(value).__name__}")
        for k in value:
            if not isinstance(k, str):
                self.fail(key, f"keys must be strings, got {k!r}")
            if k not in allowed:
                where = f"{key}.{k}" if key else k
                if where in MOVED_KEYS:
                    self.fail(where, f"has moved to {MOVED_KEYS[where]}")
                self.fail(where, f"unknown key{_suggest(k, allowed)}; allowed: {', '.join(allowed)}")
        return value

    def number(self, value: Any, key: str, integer: bool = False) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            self.fail(key, f"expected {'an integer' if integer else 'a number'}, got {value!r}")
        if integer and not (isinstance(value, int) or float(value).is_integer()):
            self.fail(key, f"expected an integer, got {value!r}")
        if not math.isfinite(value):
            self.fail(key, f"expected a finite number, got {value!r}")
        return int(value) if integer else float(value)

    def coordinate(self, value: Any, key: str) -> float:
        v = self.number(value, key)
        if abs(v) > MAX_COORDINATE:
            self.fail(key, f"|{v:g}| exceeds {MAX_COORDINATE:g} m; keep the map near the origin")
        return v

    def ranged(self, v: float, key: str, meta: dict) -> None:
        lo, hi, lo_open = meta.get("lo"), meta.get("hi"), meta.get("lo_open")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            self.fail(key, f"must be {'>' if lo_open else '>='} {lo}, got {v}")
        if hi is not None and v > hi:
            self.fail(key, f"must be <= {hi}, got {v}")

    def vehicle(self, value: Any) -> VehicleParams:
        """The ``vehicle`` section: a preset's rig (``preset: NAME``) or the defaults, with the explicit keys over it."""
        keys = tuple(file_key(f) for f in dataclasses.fields(VehicleParams))
        data = dict(self.mapping(value, "vehicle", keys + ("preset", "calibration")))
        if "calibration" in data:
            self.calibration = self.path(data.pop("calibration"), "vehicle.calibration")
        if "preset" not in data:
            return self.dataclass(VehicleParams, data, "vehicle")
        name = data.pop("preset")
        if not isinstance(name, str) or name not in PRESETS:
            hint = _suggest(name, PRESETS) if isinstance(name, str) else ""
            self.fail("vehicle.preset", f"unknown rig preset {name!r}{hint}; known: {', '.join(PRESETS)}")
        return self.dataclass(VehicleParams, data, "vehicle", base=PRESETS[name].vehicle)

    def dataclass(self, cls: type, value: Any, key: str, base: Any = None):
        """``cls`` from the mapping ``value``: each key checked and converted, the rest from ``base`` (an instance of
        ``cls``) when given, else the defaults."""
        fields = dataclasses.fields(cls)
        hints = typing.get_type_hints(cls)
        keys = {file_key(f): f for f in fields}
        data = self.mapping(value, key, tuple(keys))
        kwargs = {}
        for k, raw in data.items():
            f = keys[k]
            path = f"{key}.{k}" if key else k
            kwargs[f.name] = self.field_value(hints[f.name], f.metadata, raw, path)
        return cls(**kwargs) if base is None else dataclasses.replace(base, **kwargs)

    def field_value(self, typ, meta: dict, raw: Any, path: str):
        if dataclasses.is_dataclass(typ):
            return self.dataclass(typ, raw, path)
        if typ is bool:
            if not isinstance(raw, bool):
                self.fail(path, f"expected true or false, got {raw!r}")
            return raw
        if typ is str:
            if not isinstance(raw, str):
                self.fail(path, f"expected a string, got {raw!r}")
            if meta.get("choices") and raw not in meta["choices"]:
                self.fail(path, f"expected one of {', '.join(meta['choices'])}, got {raw!r}")
            return raw
        if typ in (int, float):
            v = self.number(raw, path, integer=typ is int)
            self.ranged(v, path, meta)
            return math.radians(v) if meta.get("deg") else v
        raise TypeError(f"unsupported field type {typ}")  # a programming error, not a user error

    def map(self, value: Any) -> MapSpec:
        data = self.mapping(value, "map", MAP_KEYS + ("ros_yaml",) + IMAGE_KEYS)
        if "ros_yaml" in data or "image" in data:
            return self.image_map(data)
        for k in IMAGE_KEYS:
            if k in data and k not in MAP_KEYS:
                self.fail(f"map.{k}", "belongs to an image map: give map.image (or map.ros_yaml) with it, or remove it")
        if "bounds" not in data:
            self.fail("map.bounds", "is required: [x_min, y_min, x_max, y_max] in metres")
        b = data["bounds"]
        if not isinstance(b, list) or len(b) != 4:
            self.fail("map.bounds", f"expected [x_min, y_min, x_max, y_max], got {b!r}")
        bounds = tuple(self.coordinate(v, f"map.bounds[{i}]") for i, v in enumerate(b))
        if bounds[2] <= bounds[0] or bounds[3] <= bounds[1]:
            self.fail("map.bounds", f"x_max must exceed x_min and y_max y_min, got {list(bounds)}")
        res = self.number(data.get("resolution", 0.1), "map.resolution")
        if not MAP_RESOLUTION[0] <= res <= MAP_RESOLUTION[1]:
            self.fail("map.resolution", f"must be within {list(MAP_RESOLUTION)} m, got {res}")
        cells = math.ceil((bounds[2] - bounds[0]) / res) * math.ceil((bounds[3] - bounds[1]) / res)
        if cells > MAX_CELLS:
            self.fail("map", f"{cells:.3g} grid cells at resolution {res} m exceed the limit of {MAX_CELLS:.3g}; "
                             "use a coarser resolution or smaller bounds")
        return MapSpec(bounds, res, self.obstacles(data), moving=self.moving_list(data.get("moving")))

    def obstacles(self, data: dict) -> tuple[Obstacle, ...]:
        raw_obs = data.get("obstacles", [])
        if raw_obs is None:
            raw_obs = []
        if not isinstance(raw_obs, list):
            self.fail("map.obstacles", "expected a list of {box: [...]} or {polygon: [...]} entries")
        return tuple(self.obstacle(o, f"map.obstacles[{i}]") for i, o in enumerate(raw_obs))

    def moving_list(self, value: Any) -> tuple[MovingSpec, ...]:
        if value is None:
            return ()
        if not isinstance(value, list):
            self.fail("map.moving", "expected a list of {box | polygon, trajectory, name} entries")
        if len(value) > MAX_MOVING:
            self.fail("map.moving", f"at most {MAX_MOVING} moving obstacles, got {len(value)}")
        specs = tuple(self.moving(v, f"map.moving[{i}]", f"moving {i}") for i, v in enumerate(value))
        names = [m.name for m in specs]
        for i, n in enumerate(names):
            if n in names[:i]:
                self.fail(f"map.moving[{i}].name", f"{n!r} is already the name of map.moving[{names.index(n)}]; "
                                                  "names must be unique")
        return specs

    def moving(self, value: Any, key: str, default_name: str) -> MovingSpec:
        data = self.mapping(value, key, ("name", "box", "polygon", "trajectory", "delay"))
        name = data.get("name", default_name)
        if not isinstance(name, str) or not name.strip() or not name.isprintable() or len(name) > 64:
            self.fail(f"{key}.name", f"expected a short printable name, got {name!r}")
        shapes = [k for k in ("box", "polygon") if k in data]
        if len(shapes) != 1:
            self.fail(key, "expected exactly one of box: [length, width] or polygon: [[x, y], ...] (in its own frame)")
        if "box" in data:
            b = data["box"]
            if not isinstance(b, list) or len(b) != 2:
                self.fail(f"{key}.box", f"expected [length, width] in metres, got {b!r}")
            shape = tuple(self.coordinate(v, f"{key}.box[{i}]") for i, v in enumerate(b))
            if min(shape) < MIN_BOX_SIDE:
                self.fail(f"{key}.box", f"length and width must be > 0 (at least {MIN_BOX_SIDE} m), got "
                                        f"{list(shape)}")
        else:
            shape = self.obstacle({"polygon": data["polygon"]}, key).values
        if "trajectory" not in data:
            self.fail(f"{key}.trajectory", "is required: [[t, x, y, yaw_deg], ...] with increasing times")
        raw = data["trajectory"]
        if not isinstance(raw, list) or not raw:
            self.fail(f"{key}.trajectory", f"expected a list of [t, x, y, yaw_deg] rows, got {raw!r}")
        rows = []
        for i, row in enumerate(raw):
            where = f"{key}.trajectory[{i}]"
            if not isinstance(row, list) or len(row) != 4:
                self.fail(where, f"expected [t, x, y, yaw_deg], got {row!r}")
            rows.append(tuple(self.coordinate(v, f"{where}[{j}]") for j, v in enumerate(row)))
            if i and rows[i][0] <= rows[i - 1][0]:
                self.fail(f"{where}[0]", f"times must increase: {rows[i][0]:g} s follows {rows[i - 1][0]:g} s")
        delay = self.coordinate(data.get("delay", 0.0), f"{key}.delay")
        return MovingSpec(name, "box" if "box" in data else "polygon", shape, tuple(rows), delay)

    def path(self, value: Any, key: str) -> Path:
        """A file path as written: relative ones start at the file's folder."""
        if not isinstance(value, str) or not value:
            self.fail(key, f"expected a file path, got {value!r}")
        p = Path(value)
        return (p if p.is_absolute() else (self.base_dir or Path.cwd()) / p).resolve()

    def image_map(self, data: dict) -> MapSpec:
        """``map: {ros_yaml: lot.yaml}`` or map_server's keys inline, plus obstacles on top."""
        if "bounds" in data:
            self.fail("map.bounds", "an image map's bounds are the image's extent (origin and size); remove bounds")
        if "ros_yaml" in data:
            for k in IMAGE_KEYS:
                if k in data and k != "resolution":
                    self.fail(f"map.{k}", "is read from map.ros_yaml; give map_server's keys in the ROS YAML or "
                                          "inline, not both")
            yaml_path = self.path(data["ros_yaml"], "map.ros_yaml")
            try:
                ros = read_yaml_file(yaml_path, self.error, "map_server")
            except ScenarioError as e:
                self.fail("map.ros_yaml", str(e))
            sub = type(self)(f"{yaml_path} (map.ros_yaml of {self.source})", yaml_path.parent)
            image = sub.map_server(ros, "")
            if "resolution" in data:
                res = self.number(data["resolution"], "map.resolution")
                if not math.isclose(res, image.resolution, rel_tol=1e-9, abs_tol=0.0):
                    self.fail("map.resolution", f"{res} m does not fit the image: {yaml_path} has "
                                                f"{image.resolution} m per pixel, and the grid is the image's "
                                                "pixels; remove map.resolution or make it equal")
        else:
            image = self.map_server({k: v for k, v in data.items() if k in IMAGE_KEYS}, "map.")
        return MapSpec(_image_bounds(image), image.resolution, self.obstacles(data),
                       moving=self.moving_list(data.get("moving")), image=image)

    def map_server(self, value: Any, prefix: str) -> MapImage:
        """map_server's keys (required as nav2 requires them; ``mode`` defaults to trinary) and the image."""
        data = self.mapping(value, prefix.rstrip("."), IMAGE_KEYS)
        for k in IMAGE_KEYS:
            if k not in data and k != "mode":
                self.fail(f"{prefix}{k}", f"is required in a map_server map ({', '.join(IMAGE_KEYS)})")
        res = self.number(data["resolution"], f"{prefix}resolution")
        if not MAP_RESOLUTION[0] <= res <= MAP_RESOLUTION[1]:
            self.fail(f"{prefix}resolution", f"must be within {list(MAP_RESOLUTION)} m per pixel (the grid is the "
                                             f"image's pixels), got {res}; resample the image")
        origin = data["origin"]
        if not isinstance(origin, list) or len(origin) != 3:
            self.fail(f"{prefix}origin", f"expected [x, y, yaw] (metres, radians), got {origin!r}")
        ox, oy = (self.coordinate(v, f"{prefix}origin[{i}]") for i, v in enumerate(origin[:2]))
        yaw = self.number(origin[2], f"{prefix}origin[2]")
        negate = data["negate"]
        if negate not in (0, 1) or (isinstance(negate, float)):
            self.fail(f"{prefix}negate", f"expected 0 or 1 (or true/false), got {negate!r}")
        occ = self.number(data["occupied_thresh"], f"{prefix}occupied_thresh")
        free = self.number(data["free_thresh"], f"{prefix}free_thresh")
        if not 0.0 <= free < occ <= 1.0:
            self.fail(f"{prefix}free_thresh", f"needs 0 <= free_thresh < occupied_thresh <= 1, got {free} and {occ}")
        mode = data.get("mode", "trinary")
        if mode not in MODES:
            self.fail(f"{prefix}mode", f"expected one of {', '.join(MODES)} (nav2 map_server's modes), got {mode!r}")
        path = self.path(data["image"], f"{prefix}image")
        try:
            channels, alpha = read_channels(path, MAX_CELLS)
        except MapImageError as e:
            self.fail(f"{prefix}image", str(e))
        h, w = channels.shape[:2]
        blocked = blocked_pixels(occupancy_values(channels, alpha, mode, bool(negate), occ, free))
        image = MapImage(str(path), res, (ox, oy, yaw), bool(negate), occ, free, mode, (w, h),
                         tuple(pixel_rectangles(blocked)))
        bounds = _image_bounds(image)
        if max(abs(b) for b in bounds) > MAX_COORDINATE:
            self.fail(f"{prefix}resolution", f"{w} x {h} pixels at {res} m from origin ({ox:g}, {oy:g}) reach "
                                             f"beyond {MAX_COORDINATE:g} m; the resolution does not fit the image")
        cells = math.ceil((bounds[2] - bounds[0]) / res) * math.ceil((bounds[3] - bounds[1]) / res)
        if cells > MAX_CELLS:
            self.fail(f"{prefix}resolution", f"the rotated image's grid of {cells:.3g} cells exceeds the limit of "
                                             f"{MAX_CELLS:.3g}; crop the image")
        return image

    def obstacle(self, value: Any, key: str) -> Obstacle:
        data = self.mapping(value, key, ("box", "polygon"))
        if len(data) != 1:
            self.fail(key, "expected exactly one of box: [cx, cy, length, width, yaw_deg] or polygon: [[x, y], ...]")
        if "box" in data:
            b = data["box"]
            if not isinstance(b, list) or len(b) != 5:
                self.fail(f"{key}.box", f"expected [cx, cy, length, width, yaw_deg], got {b!r}")
            vals = tuple(self.coordinate(v, f"{key}.box[{i}]") for i, v in enumerate(b))
            if vals[2] < MIN_BOX_SIDE or vals[3] < MIN_BOX_SIDE:
                self.fail(f"{key}.box", f"length and width must be > 0 (at least {MIN_BOX_SIDE} m), got {vals[2]} and "
                                        f"{vals[3]}")
            return Obstacle("box", vals)
        pts = data["polygon"]
        if not isinstance(pts, list) or len(pts) < 3:
            self.fail(f"{key}.polygon", "expected at least three [x, y] vertices")
        verts = []
        for i, v in enumerate(pts):
            if not isinstance(v, list) or len(v) != 2:
                self.fail(f"{key}.polygon[{i}]", f"expected [x, y], got {v!r}")
            verts.append((self.coordinate(v[0], f"{key}.polygon[{i}][0]"),
                          self.coordinate(v[1], f"{key}.polygon[{i}][1]")))
        if not is_convex(np.array(verts)):
            self.fail(f"{key}.polygon", "must be convex with distinct vertices; split a concave shape into convex parts")
        return Obstacle("polygon", tuple(verts))


def _image_bounds(image: MapImage) -> tuple[float, float, float, float]:
    return image_frame(image.origin, image.resolution, image.size)[0]


def _check_geometry(r: _Reader, sc: Scenario) -> None:
    v = sc.vehicle
    if v.trailer_front >= v.trailer_wheelbase and not v.fifth_wheel:
        r.fail("vehicle.trailer_front", f"must be less than trailer_wheelbase ({v.trailer_wheelbase} m) so the "
                                        f"trailer body clears the hitch, got {v.trailer_front} (a semitrailer whose "
                                        f"body reaches over the tractor: coupling: fifth_wheel)")
    if v.trailer_length <= 0.0:
        r.fail("vehicle.trailer_rear", "trailer_front + trailer_rear must be > 0: the trailer body needs a length")
    if v.fifth_wheel and not -v.hitch_offset < v.cab_back < v.wheelbase + v.front_overhang:
        r.fail("vehicle.cab_back", f"the back of the cab must lie ahead of the fifth wheel (cab_back > -hitch_offset "
                                   f"= {-v.hitch_offset:g} m) and behind the front bumper (cab_back < wheelbase + "
                                   f"front_overhang = {v.wheelbase + v.front_overhang:g} m), got {v.cab_back:g}")
    if v.drawbar_gap <= 0.0:
        behind = "the back of the cab" if v.fifth_wheel else "the car's rear bumper"
        formula = "+ cab_back" if v.fifth_wheel else "- rear_overhang"
        r.fail("vehicle.trailer_front", f"the trailer body would overlap the car with the rig straight: it must start "
                                        f"behind {behind} (hitch_offset + trailer_wheelbase - trailer_front "
                                        f"{formula} = {v.drawbar_gap:.3f} m must be > 0); shorten trailer_front or "
                                        f"move the hitch back")
    if -v.hitch_offset >= v.wheelbase:
        r.fail("vehicle.hitch_offset", f"a coupling ahead of the rear axle must stay behind the front axle "
                                       f"(-hitch_offset < wheelbase {v.wheelbase} m), got {v.hitch_offset}")
    true = actual_vehicle(v, sc.disturbances.model_error)
    for key, value in (("wheelbase", true.wheelbase), ("trailer_wheelbase", true.trailer_wheelbase)):
        if value <= 0.0:
            r.fail(f"disturbances.model_error.{key}", f"leaves the simulated rig's {key} at {value:.3f} m; it must "
                                                      f"stay > 0 (the offset is added to vehicle.{key})")
    if (true.trailer_front >= true.trailer_wheelbase and not true.fifth_wheel) or true.drawbar_gap <= 0.0:
        r.fail("disturbances.model_error", "the simulated rig's trailer body would reach the hitch or overlap the car; "
                                           "make the offsets smaller")
    if abs(sc.start.hitch) > v.max_hitch:
        r.fail("start.hitch_deg", f"|{math.degrees(sc.start.hitch):.1f}| exceeds vehicle.max_hitch_deg "
                                  f"({math.degrees(v.max_hitch):.1f})")
    x0, y0, x1, y1 = sc.map.bounds
    for name, pose in (("start", sc.start), ("goal", sc.goal)):
        if not (x0 <= pose.x <= x1 and y0 <= pose.y <= y1):
            r.fail(f"{name}", f"({pose.x}, {pose.y}) lies outside map.bounds {list(sc.map.bounds)}")
    checker = FootprintChecker.build(sc.world, v)
    clear = float(checker.clearance(sc.start_state()))
    if clear < 0.0:
        r.fail("start", f"the rig's footprint overlaps an obstacle or the map edge (by {-clear:.2f} m); "
                        "move the start pose")
    moving = sc.world.moving
    if moving and not sc.controller.clearance:
        r.fail("controller.clearance", "is false, but the tracker keeps clear of map.moving through its clearance "
                                       "rows; set it true or remove map.moving")
    if moving:
        overlap = moving_clearances(sc.start_state(), v, moving, 0.0)
        i = int(np.argmin(overlap))
        if overlap[i] < 0.0:
            r.fail(f"map.moving[{i}]", f"{moving[i].name!r} overlaps the rig at its start (t = 0 s) by "
                                       f"{-overlap[i]:.2f} m; start it elsewhere or later")
    # The goal fixes only the trailer pose, so only the trailer body is checked there.
    goal_trailer = trailer_polygon(state_from_trailer(sc.goal.x, sc.goal.y, sc.goal.yaw, 0.0, v), v)
    clear = float(checker.polygon_clearance(goal_trailer))
    if clear < 0.0:
        r.fail("goal", f"the trailer's footprint at the goal overlaps an obstacle or the map edge (by {-clear:.2f} m)")


def parse(data: Any, source: str = "<memory>", default_name: str = "scenario",
          base_dir: Path | None = None) -> Scenario:
    """Validate a parsed YAML document and build the resolved :class:`Scenario`.

    ``base_dir`` is where relative file paths (a map image, a ROS map YAML) start: the scenario file's folder
    (None: the working directory; the resolved scenario holds absolute paths).
    """
    r = _Reader(source, base_dir)
    if data is None:
        r.fail("", "the file is empty; a scenario needs at least map, start and goal")
    data = r.mapping(data, "", TOP_KEYS)
    if "version" in data and (isinstance(data["version"], bool) or data["version"] != FORMAT_VERSION):
        r.fail("version", f"this stack reads scenario format {FORMAT_VERSION}, got {data['version']!r}")
    for required in ("map", "start", "goal"):
        if required not in data:
            r.fail(required, "is required")
    name = data.get("name", default_name)
    if not isinstance(name, str) or not name or any(c in name for c in "/\\\0") or name.startswith("."):
        r.fail("name", f"expected a plain name usable as a folder name, got {name!r}")
    sections = {k: r.vehicle(data.get(k)) if k == "vehicle" else r.dataclass(cls, data.get(k), k)
                for k, cls in SECTIONS.items()}
    # A rig larger than a car's scales the lengths the scenario left at their defaults (stack.rig_defaults).
    sections["planner"], sections["controller"] = scaled_defaults(
        sections["vehicle"], sections["planner"], sections["controller"],
        {k: data.get(k) for k in ("planner", "controller")})
    if r.calibration is not None:
        cal = read_calibration(r.calibration)
        ctl = sections["controller"]
        sections["controller"] = dataclasses.replace(ctl, estimate_bias=True,
                                                     observer=observer_from(cal, sections["vehicle"], ctl.observer))
    sc = Scenario(name=name, map=r.map(data["map"]), source=source, **sections)
    _check_geometry(r, sc)
    return sc


def load(path: str | Path) -> Scenario:
    """Read and validate a scenario file."""
    path = Path(path)
    return parse(read_yaml_file(path, ScenarioError, "scenario"), str(path), default_name=path.stem,
                 base_dir=path.resolve().parent)


def _dataclass_to_dict(obj) -> dict:
    return {file_key(f): file_value(obj, f) for f in dataclasses.fields(obj)}


def file_value(obj, f: dataclasses.Field):
    """Field ``f`` of the section ``obj`` as the resolved file writes it: degrees where the file uses degrees, a
    nested section as its mapping."""
    v = getattr(obj, f.name)
    if dataclasses.is_dataclass(v):
        return _dataclass_to_dict(v)
    return round(math.degrees(v), 10) if f.metadata.get("deg") else v


def to_dict(sc: Scenario) -> dict:
    """The resolved scenario in file format (degrees where the file uses degrees)."""
    obstacles = [{o.kind: list(o.values) if o.kind == "box" else [list(p) for p in o.values]} for o in sc.map.obstacles]
    out: dict[str, Any] = {"version": FORMAT_VERSION, "name": sc.name}
    out["vehicle"] = _dataclass_to_dict(sc.vehicle)
    image = sc.map.image
    if image is None:
        out["map"] = {"bounds": list(sc.map.bounds), "resolution": sc.map.resolution, "obstacles": obstacles}
    else:
        out["map"] = {"image": image.image, "resolution": image.resolution, "origin": list(image.origin),
                      "negate": int(image.negate), "occupied_thresh": image.occupied_thresh,
                      "free_thresh": image.free_thresh, "mode": image.mode, "obstacles": obstacles}
    out["map"]["moving"] = [{"name": m.name, m.kind: [list(p) for p in m.shape] if m.kind == "polygon"
                             else list(m.shape), "trajectory": [list(row) for row in m.trajectory],
                             "delay": m.delay} for m in sc.map.moving]
    for k in SECTIONS:
        if k != "vehicle":
            out[k] = _dataclass_to_dict(getattr(sc, k))
    return out


def dump(sc: Scenario) -> str:
    """The resolved scenario as YAML text that :func:`load` reads back to an equal scenario."""
    return yaml.safe_dump(to_dict(sc), sort_keys=False, default_flow_style=None)
