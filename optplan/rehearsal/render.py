"""Photos rendered from the scene's own surface, as the survey's camera would take them.

Problem
-------
Give the structure-from-motion engine the images the plan's photos would be, from what optplan knows of the site:
the surface (the DEM's TIN, the meshes' triangles, the boxes, the cylinders and, without terrain, the floor), the
camera (a pinhole of the survey's focal length and sensor, no distortion) and each photo's pose.

Method
------
Every obstacle becomes triangles (:func:`scene_triangles`; a cylinder a prism of :data:`CYLINDER_SIDES` sides) and
one ray a pixel, through its centre, is cast on them with Embree (embreex). A hit's grey level is
a Lambertian shade under a fixed sky and sun times a texture of the point: the user's orthophoto draped on the
ground in plan view (:class:`OrthoTexture`), or a seeded procedural rock texture (:class:`RockTexture`): solid value
noise of the 3-D point, so that one point of the rock looks the same from every photo, with octaves from two pixels
of the render at the survey's standoff to a few metres. Sky is black (no feature is matched on it).

Rendered photos are an upper bound on real ones: no lens distortion, blur, noise, exposure change, vegetation,
moving water or specular rock.
"""

from __future__ import annotations

import hashlib
import logging
import math
import os
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np

import apf
from optplan.errors import InputError, OptplanError
from optplan.photogrammetry.camera import Camera, camera_axes

__all__ = ["Intrinsics", "Texture", "RockTexture", "OrthoTexture", "SceneSurface", "scene_triangles", "load_orthophoto",
           "render", "CYLINDER_SIDES"]

CYLINDER_SIDES = 256
"""Sides of the prism a cylinder is rendered as (its faceting error: ``r (1 - cos(pi / 256))``, 0.08 mm a metre)."""
_SUN = np.array([0.45, -0.35, 0.82])
_SUN /= np.linalg.norm(_SUN)
_SKY, _DIRECT = 0.35, 0.65
log = logging.getLogger(__name__)


class RenderError(OptplanError):
    """The scene cannot be rendered (no ray caster, or no surface)."""


@dataclass(frozen=True)
class Intrinsics:
    """A pinhole camera of ``width`` x ``height`` pixels with focal length ``f`` pixels and the principal point at
    the image centre (COLMAP's pixel convention: the centre of the top-left pixel is (0.5, 0.5))."""

    width: int
    height: int
    f: float

    @classmethod
    def of(cls, camera: Camera, width_px: int) -> Intrinsics:
        """The survey camera scaled to an image ``width_px`` wide."""
        scale = width_px / camera.image_width_px
        return cls(int(width_px), max(1, round(camera.image_height_px * scale)),
                   camera.focal_mm / camera.pixel_pitch_mm * scale)

    @property
    def centre(self) -> tuple[float, float]:
        return self.width / 2.0, self.height / 2.0


class Texture(Protocol):
    """Albedo (0..1) of surface points ``(n, 3)``."""

    def __call__(self, points: np.ndarray) -> np.ndarray: ...

    @property
    def key(self) -> str:
        """What identifies it in the render cache."""
        ...


@dataclass(frozen=True)
class RockTexture:
    """Seeded solid value noise: octaves of wavelength ``finest_m`` doubling up to ``coarsest_m``, amplitudes as the
    wavelength's 0.3 power (fine detail nearly as strong as coarse: what SIFT finds on weathered rock)."""

    seed: int
    finest_m: float
    coarsest_m: float = 4.0

    def __post_init__(self) -> None:
        if not 0 < self.finest_m <= self.coarsest_m:
            raise InputError("rehearsal", "texture", (self.finest_m, self.coarsest_m), "expected 0 < finest <= "
                             "coarsest wavelength, m")

    @property
    def key(self) -> str:
        return f"rock2:{self.seed}:{self.finest_m:.6g}:{self.coarsest_m:.6g}"

    def __call__(self, points: np.ndarray) -> np.ndarray:
        rng = np.random.default_rng(self.seed)
        table = rng.random(1 << 20, dtype=np.float32)
        octaves = max(1, int(math.floor(math.log2(self.coarsest_m / self.finest_m))) + 1)
        total, weight = np.zeros(len(points), dtype=np.float32), 0.0
        for k in range(octaves):
            wavelength = self.finest_m * 2.0 ** k
            a = wavelength ** 0.3
            total += a * _value_noise(points / wavelength, table, k)
            weight += a
        x = total / weight                              # about 0.5, spread about 0.1
        return np.clip(0.5 + 2.5 * (x - 0.5), 0.02, 0.98)


def _value_noise(q: np.ndarray, table: np.ndarray, octave: int) -> np.ndarray:
    """Trilinear value noise on the integer lattice (smoothstep weights), values from ``table`` by a hash of the
    lattice corner and the octave (32-bit arithmetic, wrapping)."""
    base = np.floor(q)
    f = (q - base).astype(np.float32)
    f = f * f * (3 - 2 * f)
    i = (base.astype(np.int64) + 1_000_003 * (octave + 1)).astype(np.uint32)
    mask = np.uint32(len(table) - 1)
    h = [[i[:, a] * p, (i[:, a] + np.uint32(1)) * p] for a, p in enumerate(_PRIMES)]
    w = [[1 - f[:, a], f[:, a]] for a in range(3)]
    out = np.zeros(len(q), dtype=np.float32)
    for dx in (0, 1):
        for dy in (0, 1):
            hxy, wxy = h[0][dx] ^ h[1][dy], w[0][dx] * w[1][dy]
            for dz in (0, 1):
                k = hxy ^ h[2][dz]
                k ^= k >> np.uint32(13)
                out += wxy * w[2][dz] * table[k & mask]
    return out


_PRIMES = (np.uint32(73_856_093), np.uint32(19_349_663), np.uint32(83_492_791))


@dataclass(frozen=True)
class OrthoTexture:
    """An orthophoto draped in plan view: grey levels ``image`` ``(rows, cols)`` (0..1) over the ENU rectangle
    ``(x0, y0)``-``(x1, y1)`` (row 0 at ``y1``, north up), a :class:`RockTexture` ``detail`` added below its pixel
    (a real orthophoto has no detail finer than its pixel, and a rendered photo at a finer GSD would be blank)."""

    image: np.ndarray
    x0: float
    y0: float
    x1: float
    y1: float
    detail: RockTexture
    name: str = "orthophoto"

    @property
    def key(self) -> str:
        digest = hashlib.sha256(np.ascontiguousarray(self.image).tobytes()).hexdigest()[:16]
        return f"ortho:{digest}:{self.x0:.6g},{self.y0:.6g},{self.x1:.6g},{self.y1:.6g}:{self.detail.key}"

    def __call__(self, points: np.ndarray) -> np.ndarray:
        from scipy.ndimage import map_coordinates

        rows, cols = self.image.shape
        c = (points[:, 0] - self.x0) / (self.x1 - self.x0) * cols - 0.5
        r = (self.y1 - points[:, 1]) / (self.y1 - self.y0) * rows - 0.5
        base = map_coordinates(self.image, [r, c], order=1, mode="nearest")
        return np.asarray(np.clip(base + 0.5 * (self.detail(points) - 0.5), 0.02, 0.98), dtype=float)


def scene_triangles(scene: apf.Scene) -> np.ndarray:
    """The scene's surface as triangles ``(F, 3, 3)``, ENU metres: terrain and meshes as they are, boxes and
    cylinders (a prism of :data:`CYLINDER_SIDES` sides) closed, and the floor (``bounds_min``'s height, over the
    bounds) when the scene has no terrain."""
    from apf.obstacles.box import Box
    from apf.obstacles.cylinder import Cylinder

    parts: list[np.ndarray] = []
    for o in scene.obstacles:
        surface = getattr(o, "surface", None)
        if surface is not None:
            parts.append(surface.vertices[surface.faces])
        elif isinstance(o, Box):
            parts.append(_fans(o.faces()))
        elif isinstance(o, Cylinder):
            parts.append(_cylinder(o, scene))
        else:
            raise RenderError(f"cannot render a {type(o).__name__} obstacle (no triangles)")
    if not scene.geometry.ground:
        (x0, y0, z), (x1, y1, _) = scene.bounds_min, scene.bounds_max
        pad = max(x1 - x0, y1 - y0)
        x0, y0, x1, y1 = x0 - pad, y0 - pad, x1 + pad, y1 + pad
        parts.append(np.array([[[x0, y0, z], [x1, y0, z], [x1, y1, z]], [[x0, y0, z], [x1, y1, z], [x0, y1, z]]]))
    if not parts:
        raise RenderError("the scene has no surface to render")
    return np.concatenate(parts).astype(float)


def _fans(polygons: list[np.ndarray]) -> np.ndarray:
    return np.array([[p[0], p[k], p[k + 1]] for p in polygons for k in range(1, len(p) - 1)])


def _cylinder(c: apf.obstacles.cylinder.Cylinder, scene: apf.Scene) -> np.ndarray:
    z0, z1 = c.z if c.z is not None else (scene.bounds_min[2], scene.bounds_max[2])
    t = np.linspace(0.0, 2 * np.pi, CYLINDER_SIDES, endpoint=False)
    ring = c.center[:2] + c.radius * np.column_stack([np.cos(t), np.sin(t)])
    nxt = np.roll(ring, -1, axis=0)
    lo, hi = np.column_stack([ring, np.full(len(t), z0)]), np.column_stack([ring, np.full(len(t), z1)])
    lo2, hi2 = np.column_stack([nxt, np.full(len(t), z0)]), np.column_stack([nxt, np.full(len(t), z1)])
    sides = np.concatenate([np.stack([lo, lo2, hi2], 1), np.stack([lo, hi2, hi], 1)])
    caps = [_fans([lo]), _fans([hi])]
    return np.concatenate([sides, *caps])


class SceneSurface:
    """The scene's triangles with a ray caster (Embree through trimesh) and their normals."""

    def __init__(self, scene: apf.Scene):
        try:
            from embreex import mesh_construction, rtcore_scene
        except ImportError as e:
            raise RenderError(f"the rehearsal's ray caster is not installed ({e}): pip install -e \".[rehearsal]\""
                              ) from None
        tri = scene_triangles(scene)
        self.triangles = tri
        n = np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])
        self.normals = n / np.maximum(np.linalg.norm(n, axis=1), 1e-300)[:, None]
        self._scene = rtcore_scene.EmbreeScene()
        mesh_construction.TriangleMesh(self._scene, tri.astype(np.float32))

    def cast(self, origin: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """First hits of rays from ``origin`` along unit ``dirs`` ``(n, 3)``: ray indices, triangle indices, hit
        points (Embree's single precision: micrometres at the survey's standoffs)."""
        d = dirs.astype(np.float32)
        res = self._scene.run(np.broadcast_to(origin, d.shape).astype(np.float32), d, output=1)
        ray = np.flatnonzero(res["primID"] >= 0)
        return ray, res["primID"][ray].astype(np.int64), origin + res["tfar"][ray, None].astype(float) * dirs[ray]


def render(surface: SceneSurface, texture: Texture, K: Intrinsics, position: np.ndarray, yaw_rad: float,
           pitch_deg: float) -> np.ndarray:
    """The grey image ``(height, width)`` uint8 a camera ``K`` at ``position`` with heading ``yaw_rad`` and gimbal
    pitch ``pitch_deg`` takes of ``surface`` (see the module docstring)."""
    axis, right, up = (a[0] for a in camera_axes(yaw_rad, pitch_deg))
    cx, cy = K.centre
    u = (np.arange(K.width) + 0.5 - cx) / K.f
    v = (np.arange(K.height) + 0.5 - cy) / K.f
    uu, vv = np.meshgrid(u, v)
    dirs = axis + uu.reshape(-1, 1) * right - vv.reshape(-1, 1) * up
    dirs /= np.linalg.norm(dirs, axis=1)[:, None]
    ray, tri, hit = surface.cast(np.asarray(position, dtype=float), dirs)
    n = surface.normals[tri]
    n = np.where(((n * dirs[ray]).sum(axis=1) > 0)[:, None], -n, n)       # the side the camera sees
    shade = _SKY + _DIRECT * np.clip(n @ _SUN, 0.0, None)
    grey = np.zeros(K.width * K.height, dtype=np.float32)
    grey[ray] = texture(hit) * shade
    return (255.0 * np.clip(grey, 0.0, 1.0) ** (1 / 2.2) + 0.5).astype(np.uint8).reshape(K.height, K.width)


def pose_key(scene_digest: str, texture: Texture, K: Intrinsics, position: np.ndarray, yaw_rad: float,
             pitch_deg: float) -> str:
    """A render's name in the cache: the digest of everything it depends on."""
    text = (f"{scene_digest}|{texture.key}|{K.width}x{K.height}:{K.f:.9g}|"
            + ",".join(f"{v:.6f}" for v in (*position, yaw_rad, pitch_deg)))
    return hashlib.sha256(text.encode()).hexdigest()[:32]


def render_to(path: Path, cache: Path | None, key: str, make: Callable[[], np.ndarray]) -> None:
    """Write the render ``key`` to ``path`` (PNG): copied from ``cache`` (a folder of PNGs) when it holds it, else
    made, written, and stored there."""
    from PIL import Image

    cached = None if cache is None else cache / f"{key}.png"
    if cached is not None and cached.is_file():
        shutil.copyfile(cached, path)
        return
    Image.fromarray(make()).save(path, compress_level=1)
    if cached is not None:
        cached.parent.mkdir(parents=True, exist_ok=True)
        tmp = cached.with_name(f".{key}.{os.getpid()}.tmp")
        shutil.copyfile(path, tmp)
        tmp.replace(cached)

MAX_ORTHO_PX = 4096
"""Largest side of the ENU grid an orthophoto is resampled onto, px."""


def load_orthophoto(path: str | Path, scene: apf.Scene, seed: int = 0) -> OrthoTexture:
    """An orthophoto GeoTIFF (any CRS; grey or RGB, its mean taken) resampled onto an ENU grid over the scene's
    bounds at its own pixel size (at most :data:`MAX_ORTHO_PX` a side), with a procedural detail finer than its
    pixel; nodata and the area outside it grey.

    Raises
    ------
    InputError
        A file that does not read as a georeferenced raster, a scene without an origin (nothing places the photo),
        or an orthophoto that does not overlap the scene.
    """
    import pymap3d
    import pyproj
    import rasterio
    from scipy.ndimage import map_coordinates

    key = "--texture"
    if scene.origin is None:
        raise InputError("command line", key, str(path), f"the scene {scene.name!r} has no origin: nothing places an "
                         "orthophoto in it (add origin: {lat, lon, alt})")
    try:
        with rasterio.open(path) as src:
            if src.crs is None:
                raise InputError(str(path), "crs", None, "the orthophoto has no CRS: give a georeferenced GeoTIFF")
            data = src.read(masked=True).astype(np.float64)
            T, crs = src.transform, pyproj.CRS(src.crs)
    except rasterio.errors.RasterioError as e:
        raise InputError("command line", key, str(path), f"does not read as a raster ({e})") from None
    grey = data.mean(axis=0)
    valid = ~np.ma.getmaskarray(grey)
    img = np.ma.filled(grey, np.nan)
    top = np.nanpercentile(img, 99.5) if valid.any() else np.nan
    if not np.isfinite(top) or top <= 0:
        raise InputError(str(path), "<pixels>", None, "the orthophoto holds no valid pixel")
    img = np.clip(img / top, 0.0, 1.0)
    (x0, y0, _), (x1, y1, _) = scene.bounds_min, scene.bounds_max
    to = pyproj.Transformer.from_crs("EPSG:4326", crs, always_xy=True)
    o = scene.origin
    lat, lon, _ = pymap3d.enu2geodetic(np.array([x0, x1]), np.array([y0, y1]), 0.0, o.lat, o.lon, o.alt)
    ex, ey = to.transform(lon, lat)
    pixel_m = max((x1 - x0) / max(abs(ex[1] - ex[0]) / abs(T.a), 1.0), 0.01)
    n_x = int(min(MAX_ORTHO_PX, max(2, round((x1 - x0) / pixel_m))))
    n_y = int(min(MAX_ORTHO_PX, max(2, round((y1 - y0) / pixel_m))))
    gx = x0 + (np.arange(n_x) + 0.5) * (x1 - x0) / n_x
    gy = y1 - (np.arange(n_y) + 0.5) * (y1 - y0) / n_y
    X, Y = np.meshgrid(gx, gy)
    lat, lon, _ = pymap3d.enu2geodetic(X.ravel(), Y.ravel(), 0.0, o.lat, o.lon, o.alt)
    cx, cy = to.transform(lon, lat)
    inv = ~T
    cx, cy = np.asarray(cx), np.asarray(cy)
    col, row = inv.a * cx + inv.b * cy + inv.c, inv.d * cx + inv.e * cy + inv.f
    inside = (col >= 0) & (col < img.shape[1]) & (row >= 0) & (row < img.shape[0])
    if not inside.any():
        raise InputError("command line", key, str(path), f"does not overlap the scene {scene.name!r}'s bounds")
    filled = np.where(valid, img, 0.5)
    out = map_coordinates(filled, [np.asarray(row) - 0.5, np.asarray(col) - 0.5], order=1, mode="nearest")
    out[~inside] = 0.5
    return OrthoTexture(out.reshape(n_y, n_x), x0, y0, x1, y1, RockTexture(seed, pixel_m / 4, pixel_m),
                        name=Path(path).name)
