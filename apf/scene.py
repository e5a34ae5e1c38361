"""The scene model: axis-aligned box obstacles, workspace bounds, start, goal and clearance.

A scene is loaded once, validated at the door (:class:`~apf.errors.SceneError` names file, key and value) and
is immutable afterwards. Coordinates are metres in ENU (x east, y north, z up). 2-D scenes live in the x-y plane
and fly at ``altitude``. An optional geodetic ``origin`` (WGS84) places the ENU frame on the Earth.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from apf.errors import SceneError

__all__ = ["Box", "Origin", "Scene", "load_scene", "scene_from_dict", "scene_from_rotorpy_world", "DEFAULT_BETA",
           "DEFAULT_GAMMA"]

DEFAULT_BETA = 1.0
"""Default peak height of an obstacle's field (dimensionless)."""
DEFAULT_GAMMA = 6.0
"""Default steepness of an obstacle's field, 1/m."""

_TOP_KEYS = {"name", "dimension", "bounds", "start", "goal", "clearance", "altitude", "field", "obstacles",
             "vehicle", "origin"}
_BOX_KEYS = {"type", "min", "max", "center", "size", "beta", "gamma", "name"}
_ORIGIN_KEYS = ("lat", "lon", "alt")
ORIGIN_ALT_RANGE_M = (-1000.0, 10000.0)
"""Altitudes accepted for an origin, m (below the Dead Sea shore to above Everest, with margin)."""


@dataclass(frozen=True)
class Box:
    """An axis-aligned box obstacle with its own field parameters.

    Attributes
    ----------
    lo, hi : numpy.ndarray
        Lower and upper corner, metres, shape ``(d,)``, ``lo < hi`` on every axis.
    beta : float
        Peak height of the sigmoid field of this box (dimensionless, > 0).
    gamma : float
        Steepness of the sigmoid field, 1/m (> 0).
    """

    lo: np.ndarray
    hi: np.ndarray
    beta: float = DEFAULT_BETA
    gamma: float = DEFAULT_GAMMA

    @property
    def center(self) -> np.ndarray:
        return (self.lo + self.hi) / 2

    @property
    def size(self) -> np.ndarray:
        return self.hi - self.lo

    def inflated(self, margin: float) -> Box:
        """The box grown by ``margin`` metres on every side (same field parameters)."""
        return Box(self.lo - margin, self.hi + margin, self.beta, self.gamma)


@dataclass(frozen=True)
class Origin:
    """The geodetic position of a scene's ENU origin (WGS84).

    Attributes
    ----------
    lat, lon : float
        Latitude (-90..90) and longitude (-180..180), degrees.
    alt : float
        Height of the origin, m (the terrain's vertical datum, taken as ellipsoidal height).
    """

    lat: float
    lon: float
    alt: float = 0.0


@dataclass(frozen=True)
class Scene:
    """A known static scene to plan in.

    Attributes
    ----------
    name : str
        Scene name (the file stem when the file gives none).
    dimension : int
        2 or 3.
    bounds_min, bounds_max : numpy.ndarray
        Workspace corners, metres, shape ``(d,)``.
    start, goal : numpy.ndarray
        Start and goal positions, metres, shape ``(d,)``.
    clearance : float
        Required minimum distance from the vehicle's path to any obstacle surface, metres.
    obstacles : tuple of Box
        The obstacles.
    altitude : float
        Flight altitude of a 2-D scene, metres (ignored in 3-D).
    beta, gamma : float
        Field defaults of the scene (the obstacles carry their own, possibly overridden, values).
    vehicle : str or Mapping or None
        A vehicle profile name or mapping, resolved by :mod:`optplan`; ``None`` means the default profile.
    origin : Origin or None
        Where the ENU origin is on the Earth; ``None`` when the scene file gives none.
    source : str
        Where the scene came from (file path or ``"<mapping>"``), used in messages.
    """

    name: str
    dimension: int
    bounds_min: np.ndarray
    bounds_max: np.ndarray
    start: np.ndarray
    goal: np.ndarray
    clearance: float
    obstacles: tuple[Box, ...] = ()
    altitude: float = 1.0
    beta: float = DEFAULT_BETA
    gamma: float = DEFAULT_GAMMA
    vehicle: str | Mapping[str, Any] | None = None
    origin: Origin | None = None
    source: str = "<mapping>"
    _arrays: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def lo(self) -> np.ndarray:
        """Lower corners of all obstacles, shape ``(M, d)``."""
        return self._stack("lo")

    @property
    def hi(self) -> np.ndarray:
        """Upper corners of all obstacles, shape ``(M, d)``."""
        return self._stack("hi")

    def _stack(self, attr: str) -> np.ndarray:
        if attr not in self._arrays:
            rows = [getattr(b, attr) for b in self.obstacles]
            self._arrays[attr] = np.array(rows, dtype=float).reshape(len(rows), self.dimension)
        return self._arrays[attr]

    def lift(self, points: np.ndarray) -> np.ndarray:
        """Points of the scene, ``(n, d)``, as 3-D ENU points ``(n, 3)``: a 2-D scene flies at ``altitude``."""
        points = np.atleast_2d(np.asarray(points, dtype=float))
        if self.dimension == 3:
            return points
        return np.column_stack([points, np.full(len(points), self.altitude)])

    def with_endpoints(self, start: Sequence[float], goal: Sequence[float]) -> Scene:
        """The same scene with a new start and goal (validated like a file's)."""
        data = self.to_dict()
        data["start"], data["goal"] = list(map(float, start)), list(map(float, goal))
        return scene_from_dict(data, source=self.source)

    def to_dict(self) -> dict[str, Any]:
        """The scene as a mapping in the scene-file format (round-trips through :func:`scene_from_dict`)."""
        data: dict[str, Any] = {
            "name": self.name, "dimension": self.dimension,
            "bounds": {"min": self.bounds_min.tolist(), "max": self.bounds_max.tolist()},
            "start": self.start.tolist(), "goal": self.goal.tolist(), "clearance": self.clearance,
            "field": {"beta": self.beta, "gamma": self.gamma},
            "obstacles": [{"type": "box", "min": b.lo.tolist(), "max": b.hi.tolist(), "beta": b.beta,
                           "gamma": b.gamma} for b in self.obstacles],
        }
        if self.dimension == 2:
            data["altitude"] = self.altitude
        if self.vehicle is not None:
            data["vehicle"] = self.vehicle if isinstance(self.vehicle, str) else dict(self.vehicle)
        if self.origin is not None:
            data["origin"] = {"lat": self.origin.lat, "lon": self.origin.lon, "alt": self.origin.alt}
        return data


def load_scene(path: str | Path, *, start: Sequence[float] | None = None, goal: Sequence[float] | None = None,
               clearance: float | None = None) -> Scene:
    """Load and validate a scene file.

    Parameters
    ----------
    path : str or Path
        A YAML or JSON scene file (``../shared/design.md`` format), or a RotorPy world file
        (``{"bounds": {"extents": [...]}, "blocks": [...]}``).
    start, goal : sequence of float, optional
        Override (scene file) or supply (RotorPy world, where they are required) the endpoints.
    clearance : float, optional
        Override the scene's clearance (for RotorPy worlds, default 0.3 m).

    Raises
    ------
    SceneError
        If the file cannot be read or the scene is not valid; the message names the file, key and value.
    """
    path = Path(path)
    source = str(path)
    try:
        text = path.read_text()
    except OSError as e:
        raise SceneError(source, "<file>", str(path), f"cannot be read ({e.strerror or e})") from e
    try:
        data = json.loads(text, object_pairs_hook=_unique_keys) if path.suffix.lower() == ".json" else \
            yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except _DuplicateKey as e:
        raise SceneError(source, e.key, e.value, "is given twice: keep one") from e
    except (json.JSONDecodeError, yaml.YAMLError) as e:
        raise SceneError(source, "<file>", str(path), f"is not valid {path.suffix.lstrip('.') or 'YAML'}: {e}") from e
    if not isinstance(data, Mapping):
        raise SceneError(source, "<top level>", type(data).__name__, "a scene file must hold a mapping")
    if "blocks" in data or ("bounds" in data and isinstance(data["bounds"], Mapping)
                            and "extents" in data["bounds"]):
        return scene_from_rotorpy_world(data, start=start, goal=goal, name=path.stem, source=source,
                                        clearance=0.3 if clearance is None else clearance)
    data = dict(data)
    data.setdefault("name", path.stem)
    if start is not None:
        data["start"] = list(start)
    if goal is not None:
        data["goal"] = list(goal)
    if clearance is not None:
        data["clearance"] = clearance
    return scene_from_dict(data, source=source)


class _DuplicateKey(ValueError):
    def __init__(self, key: str, value: Any):
        self.key, self.value = key, value
        super().__init__(key)


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _DuplicateKey(key, value)
        out[key] = value
    return out


class _UniqueKeyLoader(yaml.SafeLoader):
    """YAML's safe loader, refusing a mapping that gives a key twice (YAML itself keeps the last silently)."""

    def construct_mapping(self, node, deep=False):
        pairs = [(self.construct_object(k, deep=deep), self.construct_object(v, deep=deep)) for k, v in node.value]
        return _unique_keys(pairs)


def scene_from_rotorpy_world(world: Mapping[str, Any], *, start: Sequence[float] | None,
                             goal: Sequence[float] | None, clearance: float = 0.3, name: str = "rotorpy-world",
                             source: str = "<mapping>", beta: float = DEFAULT_BETA,
                             gamma: float = DEFAULT_GAMMA) -> Scene:
    """Build a 3-D scene from a RotorPy world map (``extents = [xmin, xmax, ymin, ymax, zmin, zmax]``)."""
    if start is None or goal is None:
        missing = "start" if start is None else "goal"
        raise SceneError(source, missing, None, "a RotorPy world has no start or goal: give them "
                                                "(command line: --start X,Y,Z --goal X,Y,Z)")
    unknown = set(world) - {"bounds", "blocks"}
    if unknown:
        raise SceneError(source, sorted(unknown)[0], world[sorted(unknown)[0]],
                         "unknown key in a RotorPy world (expected bounds, blocks)")

    def extents(value: Any, key: str) -> tuple[list[float], list[float]]:
        if not isinstance(value, Mapping) or "extents" not in value:
            raise SceneError(source, key, value, "expected a mapping with 'extents'")
        e = _vector(value["extents"], 6, source, f"{key}.extents")
        return [e[0], e[2], e[4]], [e[1], e[3], e[5]]

    bmin, bmax = extents(world.get("bounds"), "bounds")
    blocks = world.get("blocks", []) or []
    if not isinstance(blocks, list):
        raise SceneError(source, "blocks", blocks, "expected a list of blocks")
    obstacles = []
    for i, block in enumerate(blocks):
        lo, hi = extents(block, f"blocks[{i}]")
        obstacles.append({"type": "box", "min": lo, "max": hi})
    data = {"name": name, "dimension": 3, "bounds": {"min": bmin, "max": bmax}, "start": list(start),
            "goal": list(goal), "clearance": clearance, "field": {"beta": beta, "gamma": gamma},
            "obstacles": obstacles}
    return scene_from_dict(data, source=source)


def scene_from_dict(data: Mapping[str, Any], *, source: str = "<mapping>") -> Scene:
    """Validate a scene mapping (the scene-file format) and build a :class:`Scene`.

    Raises
    ------
    SceneError
        On unknown keys, wrong vector lengths, ``min >= max``, non-finite numbers, ``clearance < 0``,
        ``gamma <= 0`` or ``beta <= 0``, start or goal outside the bounds or closer than the clearance to an
        obstacle, an ``origin`` with unknown keys or a latitude, longitude or altitude out of range.
    """
    if not isinstance(data, Mapping):
        raise SceneError(source, "<top level>", type(data).__name__, "a scene must be a mapping")
    unknown = sorted(set(data) - _TOP_KEYS)
    if unknown:
        raise SceneError(source, unknown[0], data[unknown[0]],
                         f"unknown key (allowed: {', '.join(sorted(_TOP_KEYS))})")
    for key in ("bounds", "start", "goal", "clearance"):
        if key not in data:
            raise SceneError(source, key, None, "is required")

    bounds = data["bounds"]
    if not isinstance(bounds, Mapping) or set(bounds) != {"min", "max"}:
        raise SceneError(source, "bounds", bounds, "expected a mapping {min: [...], max: [...]}")
    dim_raw = data.get("dimension", len(bounds["min"]) if isinstance(bounds["min"], (list, tuple)) else None)
    if isinstance(dim_raw, bool) or dim_raw not in (2, 3):
        raise SceneError(source, "dimension", dim_raw, "must be 2 or 3")
    d = int(dim_raw)
    bmin = _vector(bounds["min"], d, source, "bounds.min")
    bmax = _vector(bounds["max"], d, source, "bounds.max")
    _check_ordered(bmin, bmax, source, "bounds")

    fld = data.get("field", {}) or {}
    if not isinstance(fld, Mapping) or set(fld) - {"beta", "gamma"}:
        raise SceneError(source, "field", fld, "expected a mapping with keys beta and/or gamma")
    beta = _positive(fld.get("beta", DEFAULT_BETA), source, "field.beta")
    gamma = _positive(fld.get("gamma", DEFAULT_GAMMA), source, "field.gamma")
    clearance = _number(data["clearance"], source, "clearance")
    if clearance < 0:
        raise SceneError(source, "clearance", data["clearance"], "must be >= 0 metres")
    altitude = _number(data.get("altitude", 1.0), source, "altitude")
    if d == 3 and "altitude" in data:
        raise SceneError(source, "altitude", data["altitude"], "only 2-D scenes take an altitude")

    obstacles_raw = data.get("obstacles", []) or []
    if not isinstance(obstacles_raw, list):
        raise SceneError(source, "obstacles", obstacles_raw, "expected a list of obstacles")
    obstacles = tuple(_box(o, i, d, beta, gamma, source) for i, o in enumerate(obstacles_raw))

    vehicle = data.get("vehicle")
    if vehicle is not None and not isinstance(vehicle, (str, Mapping)):
        raise SceneError(source, "vehicle", vehicle, "expected a profile name or a mapping")
    name = data.get("name", "scene")
    if not isinstance(name, str) or not name.strip():
        raise SceneError(source, "name", name, "expected a non-empty string")

    origin = _origin(data["origin"], source) if data.get("origin") is not None else None
    start = _vector(data["start"], d, source, "start")
    goal = _vector(data["goal"], d, source, "goal")
    scene = Scene(name=name, dimension=d, bounds_min=bmin, bounds_max=bmax, start=start, goal=goal,
                  clearance=clearance, obstacles=obstacles, altitude=altitude, beta=beta, gamma=gamma,
                  vehicle=vehicle, origin=origin, source=source)
    from apf.geometry import point_box_distance  # local import: geometry imports this module

    if np.linalg.norm(goal - start) < 1e-9:
        raise SceneError(source, "goal", goal.tolist(), "is the start: there is nothing to plan")

    for key, p in (("start", start), ("goal", goal)):
        if np.any(p < bmin) or np.any(p > bmax):
            raise SceneError(source, key, p.tolist(), f"is outside the bounds {bmin.tolist()} .. {bmax.tolist()}")
        if obstacles:
            dist = point_box_distance(p[None, :], scene.lo, scene.hi)[0]
            i = int(np.argmin(dist))
            if dist[i] < clearance:
                raise SceneError(source, key, p.tolist(),
                                 f"is {dist[i]:.3f} m from obstacles[{i}], closer than the clearance "
                                 f"{clearance} m: move it or lower the clearance")
    return scene


def _box(raw: Any, i: int, d: int, beta: float, gamma: float, source: str) -> Box:
    key = f"obstacles[{i}]"
    if not isinstance(raw, Mapping):
        raise SceneError(source, key, raw, "expected a mapping {type: box, min: [...], max: [...]}")
    unknown = sorted(set(raw) - _BOX_KEYS)
    if unknown:
        raise SceneError(source, f"{key}.{unknown[0]}", raw[unknown[0]],
                         f"unknown key (allowed: {', '.join(sorted(_BOX_KEYS))})")
    if raw.get("type", "box") != "box":
        raise SceneError(source, f"{key}.type", raw.get("type"), "only 'box' obstacles are supported")
    if {"min", "max"} <= set(raw) and not {"center", "size"} & set(raw):
        lo = _vector(raw["min"], d, source, f"{key}.min")
        hi = _vector(raw["max"], d, source, f"{key}.max")
        _check_ordered(lo, hi, source, key)
    elif {"center", "size"} <= set(raw) and not {"min", "max"} & set(raw):
        center = _vector(raw["center"], d, source, f"{key}.center")
        size = _vector(raw["size"], d, source, f"{key}.size")
        if np.any(size <= 0):
            raise SceneError(source, f"{key}.size", size.tolist(), "every size must be > 0 metres")
        lo, hi = center - size / 2, center + size / 2
    else:
        raise SceneError(source, key, dict(raw), "give either min and max, or center and size")
    return Box(lo, hi, _positive(raw.get("beta", beta), source, f"{key}.beta"),
               _positive(raw.get("gamma", gamma), source, f"{key}.gamma"))


def _origin(raw: Any, source: str) -> Origin:
    """``{lat: deg, lon: deg, alt: m}`` (``alt`` optional, default 0) as an :class:`Origin`."""
    if not isinstance(raw, Mapping):
        raise SceneError(source, "origin", raw, "expected a mapping {lat: degrees, lon: degrees, alt: metres}")
    unknown = sorted(set(raw) - set(_ORIGIN_KEYS), key=str)
    if unknown:
        raise SceneError(source, f"origin.{unknown[0]}", raw[unknown[0]],
                         f"unknown key (allowed: {', '.join(_ORIGIN_KEYS)})")
    for key in ("lat", "lon"):
        if key not in raw:
            raise SceneError(source, f"origin.{key}", None, "is required (WGS84 degrees)")
    lat = _number(raw["lat"], source, "origin.lat")
    lon = _number(raw["lon"], source, "origin.lon")
    alt = _number(raw.get("alt", 0.0), source, "origin.alt")
    swapped = " (latitude first, then longitude: lat and lon look swapped)" if abs(lon) <= 90 < abs(lat) <= 180 else ""
    if not -90.0 <= lat <= 90.0:
        raise SceneError(source, "origin.lat", raw["lat"], f"latitude must be in -90..90 degrees{swapped}")
    if not -180.0 <= lon <= 180.0:
        raise SceneError(source, "origin.lon", raw["lon"], "longitude must be in -180..180 degrees")
    lo, hi = ORIGIN_ALT_RANGE_M
    if not lo <= alt <= hi:
        raise SceneError(source, "origin.alt", raw["alt"], f"altitude must be in {lo:g}..{hi:g} m")
    return Origin(lat, lon, alt)


def _number(value: Any, source: str, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise SceneError(source, key, value, "expected a number")
    if not math.isfinite(value):
        raise SceneError(source, key, value, "must be finite")
    return float(value)


def _positive(value: Any, source: str, key: str) -> float:
    x = _number(value, source, key)
    if x <= 0:
        raise SceneError(source, key, value, "must be > 0")
    return x


def _vector(value: Any, d: int, source: str, key: str) -> np.ndarray:
    if not isinstance(value, (list, tuple)) or len(value) != d:
        raise SceneError(source, key, value, f"expected a list of {d} numbers")
    return np.array([_number(v, source, f"{key}[{k}]") for k, v in enumerate(value)], dtype=float)


def _check_ordered(lo: np.ndarray, hi: np.ndarray, source: str, key: str) -> None:
    bad = np.nonzero(lo >= hi)[0]
    if bad.size:
        k = int(bad[0])
        raise SceneError(source, f"{key}.max", hi.tolist(),
                         f"must be greater than {key}.min {lo.tolist()} on every axis (axis {k} is not)")
