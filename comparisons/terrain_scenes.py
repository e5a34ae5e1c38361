"""Synthetic DEM GeoTIFFs and the two shipped terrain scenes (``python -m comparisons.terrain_scenes``).

Nothing here downloads anything: the heights are closed-form functions of the cell position, written with rasterio.

- :func:`sea_cliff_dem`: a 1 m DEM in UTM zone 33N (EPSG:32633) near Longyearbyen, Svalbard (78.2 N, 15.6 E):
  260 x 220 cells, a beach at ~2 m, a 45 m cliff face at ~70 degrees with waviness and two gullies, a plateau
  at ~47 m. float32, DEFLATE.
- :func:`hills_3arcsec_dem`: a 3 arc-second DEM in EPSG:4326 (cells of 1/1200 degree, about 93 m north-south by
  78 m east-west at 32.7 N), 48 x 64 cells, int16 heights of rolling hills between ~340 m and ~700 m with a
  north-south ridge in the middle and two plains (~400 m) where the scene's 1.8 km hop starts and ends, nodata
  (-32768) in one corner outside the area of interest (far from the scene bounds).

The plains matter: terrain's safe zone (``apf/obstacles/terrain.py``) lies above the largest height of every
triangle near a point, so on 93 m cells over a slope of 0.3 it sits some 40 m or more above the ground; start and
goal 50 m above sloping ground would be outside it.

:func:`main` writes both files and the scenes ``scenes/sea-cliff.yaml`` and ``scenes/hills-3arcsec.yaml``
(start and goal placed from the DEM's heights).
"""

from __future__ import annotations

import argparse
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypedDict

import numpy as np

__all__ = ["write_dem", "sea_cliff_dem", "hills_3arcsec_dem", "main", "SEA_CLIFF", "HILLS"]

SCENES = Path(__file__).resolve().parents[1] / "scenes"


class _Grid(TypedDict):
    """A DEM's grid: its CRS, size and upper-left corner."""

    crs: str
    rows: int
    cols: int
    cell: float
    west: float
    north: float


class _SeaCliff(_Grid):
    """The keys of :data:`SEA_CLIFF`."""

    beach: float
    cliff: float
    slope_deg: float


class _Hills(_Grid):
    """The keys of :data:`HILLS`."""

    nodata: int
    plains: tuple[tuple[float, float], tuple[float, float]]


SEA_CLIFF: _SeaCliff = {
    "crs": "EPSG:32633", "rows": 260, "cols": 220, "cell": 1.0,
    "west": 513590.0, "north": 8680890.0,            # upper-left corner of the upper-left cell, metres (UTM 33N)
    "beach": 2.0, "cliff": 45.0, "slope_deg": 70.0,  # beach height, face height, face angle
}
"""The sea-cliff DEM's parameters."""

HILLS: _Hills = {
    "crs": "EPSG:4326", "rows": 48, "cols": 64, "cell": 1.0 / 1200.0,
    "west": -116.8 - 32 / 1200, "north": 32.7 + 24 / 1200,  # upper-left corner, degrees
    "nodata": -32768,
    "plains": ((-950.0, -250.0), (830.0, 230.0)),  # metres east and north of the centre: the hop's ends
}
"""The 3 arc-second DEM's parameters."""


def write_dem(path: str | Path, heights: np.ndarray, transform, crs: str, nodata: float | None = None) -> Path:
    """Write a single-band GeoTIFF of ``heights`` (rows north to south), DEFLATE-compressed.

    Parameters
    ----------
    path : str or Path
        The file to write.
    heights : numpy.ndarray
        ``(rows, cols)`` heights, metres; its dtype is the file's (float32 and int16 get a predictor).
    transform : affine.Affine
        The raster's geotransform (``affine.Affine(dx, 0, west, 0, -dy, north)`` for a north-up raster).
    crs : str
        The CRS, e.g. ``"EPSG:32633"``.
    nodata : float, optional
        The nodata value.
    """
    import rasterio

    heights = np.asarray(heights)
    if heights.ndim != 2:
        raise ValueError(f"heights must be 2-D, got shape {heights.shape}")
    profile = {"driver": "GTiff", "height": heights.shape[0], "width": heights.shape[1], "count": 1,
               "dtype": heights.dtype.name, "crs": crs, "transform": transform, "compress": "deflate"}
    if heights.dtype.kind == "f":
        profile["predictor"] = 3
    elif heights.dtype.kind in "iu":
        profile["predictor"] = 2
    if nodata is not None:
        profile["nodata"] = nodata
    path = Path(path)
    with rasterio.open(path, "w", **profile) as dst:
        dst.write(heights, 1)
    return path


def _north_up(west: float, north: float, cell: float):
    """The geotransform of a north-up raster of square cells whose upper-left corner is ``(west, north)``."""
    from affine import Affine

    return Affine(cell, 0.0, west, 0.0, -cell, north)


def _smooth_clip(t: np.ndarray, k: float) -> np.ndarray:
    """A clamp of ``t`` to [0, 1] with its corners rounded over about ``1 / k``."""
    return (np.logaddexp(0.0, k * t) - np.logaddexp(0.0, k * (t - 1.0))) / k


def sea_cliff_heights() -> np.ndarray:
    """The sea-cliff heights, ``(260, 220)`` float32, metres (rows north to south)."""
    p = SEA_CLIFF
    rows, cols, cell = p["rows"], p["cols"], p["cell"]
    x = (np.arange(cols) + 0.5) * cell                     # metres east of the west edge
    y = p["rows"] * cell - (np.arange(rows) + 0.5) * cell  # metres north of the south edge
    X, Y = np.meshgrid(x, y)
    # the foot of the face runs east-west about 120 m north of the south edge, wavy, with two gullies cut into it
    foot = (120.0 + 3.0 * np.sin(2 * np.pi * X / 70.0) + 1.5 * np.sin(2 * np.pi * X / 23.0 + 1.0)
            + 8.0 * np.exp(-(((X - 70.0) / 8.0) ** 2)) + 5.0 * np.exp(-(((X - 160.0) / 6.0) ** 2)))
    run = p["cliff"] / math.tan(math.radians(p["slope_deg"]))  # ~16.4 m
    face = p["cliff"] * _smooth_clip((Y - foot) / run, 12.0)
    beach = p["beach"] + 0.02 * (Y - 60.0).clip(0, 50) + 0.15 * np.sin(X / 9.0) * np.cos(Y / 13.0)
    plateau = 0.4 * np.sin(X / 31.0 + 0.5) * np.sin(Y / 17.0) + 0.01 * (Y - foot - run).clip(0)
    return (beach + face + plateau * (face / p["cliff"])).astype(np.float32)


def sea_cliff_dem(path: str | Path) -> Path:
    """Write the sea-cliff DEM (see the module docstring) to ``path``."""
    p = SEA_CLIFF
    return write_dem(path, sea_cliff_heights(), _north_up(p["west"], p["north"], p["cell"]), p["crs"])


def hills_heights() -> np.ndarray:
    """The 3 arc-second hills, ``(48, 64)`` int16 metres (rows north to south), nodata in the north-east corner."""
    p = HILLS
    rows, cols = p["rows"], p["cols"]
    lat0 = p["north"] - rows * p["cell"] / 2
    my = 111_320.0 * p["cell"]                                   # metres a cell north-south (about)
    mx = 111_320.0 * p["cell"] * math.cos(math.radians(lat0))    # east-west
    x = (np.arange(cols) + 0.5 - cols / 2) * mx                  # metres from the centre
    y = (rows / 2 - np.arange(rows) - 0.5) * my
    X, Y = np.meshgrid(x, y)
    ridge_x = 0.12 * Y + 60.0 * np.sin(Y / 700.0)
    ridge = 280.0 * np.exp(-(((X - ridge_x) / 380.0) ** 2)) * (1.0 - 0.12 * np.cos(Y / 900.0))
    rolling = (40.0 * np.sin(X / 600.0 + 0.7) * np.cos(Y / 700.0) + 25.0 * np.cos(X / 420.0 - 0.4 * Y / 420.0)
               + 15.0 * np.sin((X + Y) / 350.0))
    # two plains where the hop starts and ends: no rolling within ~400 m of them, fading in over ~600 m more
    plains = sum(1.4 * np.exp(-((X - px) ** 2 + (Y - py) ** 2) / 700.0 ** 2) for px, py in HILLS["plains"])
    z = 400.0 + ridge + rolling * np.clip(1.0 - plains, 0.0, 1.0) + 0.01 * X
    out = np.rint(z).astype(np.int16)
    # the area of interest ends at a diagonal in the north-east corner (a clipped tile): nodata beyond it
    r, c = np.meshgrid(np.arange(rows), np.arange(cols), indexing="ij")
    out[(cols - 1 - c) + r < 7] = p["nodata"]
    return out


def hills_3arcsec_dem(path: str | Path) -> Path:
    """Write the 3 arc-second hills DEM (see the module docstring) to ``path``."""
    p = HILLS
    return write_dem(path, hills_heights(), _north_up(p["west"], p["north"], p["cell"]), p["crs"], nodata=p["nodata"])


def _ground(path: Path, origin: dict, points: list[tuple[float, float]]) -> list[float]:
    """The DEM's ENU height (nearest cell) below ENU points ``(x, y)`` about ``origin``."""
    import pymap3d
    import pyproj
    import rasterio

    with rasterio.open(path) as src:
        z = src.read(1).astype(float)
        to_crs = pyproj.Transformer.from_crs("EPSG:4326", src.crs.to_wkt(), always_xy=True)
        out = []
        for x, y in points:
            h = 0.0
            for _ in range(3):  # the horizontal position of an ENU point depends (a little) on its height
                lat, lon, _alt = pymap3d.enu2geodetic(x, y, h, origin["lat"], origin["lon"], origin["alt"])
                e, n = to_crs.transform(lon, lat)
                row, col = src.index(e, n)
                xy: tuple[Any, Any] = src.xy(row, col)
                lat2, lon2 = to_crs.transform(*xy, direction="INVERSE")[::-1]
                h = float(pymap3d.geodetic2enu(lat2, lon2, z[row, col], origin["lat"], origin["lon"],
                                               origin["alt"])[2])
            out.append(h)
    return out


def _centre(path: Path) -> dict:
    import pyproj
    import rasterio

    with rasterio.open(path) as src:
        e, n = src.xy(src.height // 2, src.width // 2)
        lon, lat = pyproj.Transformer.from_crs(src.crs.to_wkt(), "EPSG:4326", always_xy=True).transform(e, n)
    return {"lat": round(float(lat), 6), "lon": round(float(lon), 6), "alt": 0.0}


def _vec(v) -> str:
    return "[" + ", ".join(f"{float(a):g}" for a in v) + "]"


@dataclass(frozen=True)
class _TerrainScene:
    """What a shipped terrain scene file holds (:func:`_scene_text` writes it).

    Attributes
    ----------
    name : str
        The scene's name.
    origin : dict
        Where the ENU origin is: ``lat`` and ``lon`` (degrees), ``alt`` (metres).
    bounds_min, bounds_max : sequence of 3 floats
        The bounds, ENU metres.
    start, goal : sequence of 3 floats
        ENU metres.
    clearance : float
        Metres.
    beta, gamma : float
        The field's height and steepness (``gamma`` per metre).
    tif : str
        The DEM file, relative to the scene file.
    """

    name: str
    origin: dict
    bounds_min: Sequence[float]
    bounds_max: Sequence[float]
    start: Sequence[float]
    goal: Sequence[float]
    clearance: float
    beta: float
    gamma: float
    tif: str


def _scene_text(comment: str, scene: _TerrainScene) -> str:
    """The YAML text of ``scene``'s file, ``comment`` (one or more lines) on top as ``#`` lines."""
    origin = scene.origin
    lines = [f"# {line}" for line in comment.strip().splitlines()]
    lines += [
        f"name: {scene.name}",
        "dimension: 3",
        f"origin: {{lat: {origin['lat']}, lon: {origin['lon']}, alt: {origin['alt']:g}}}",
        f"bounds: {{min: {_vec(scene.bounds_min)}, max: {_vec(scene.bounds_max)}}}",
        f"start: {_vec(scene.start)}",
        f"goal: {_vec(scene.goal)}",
        f"clearance: {scene.clearance:g}",
        f"field: {{beta: {scene.beta:g}, gamma: {scene.gamma:g}}}",
        "obstacles:",
        f"  - {{type: terrain, file: {scene.tif}}}",
    ]
    return "\n".join(lines) + "\n"


def write_sea_cliff_scene(folder: Path) -> tuple[Path, Path]:
    """Write ``sea-cliff.tif`` and ``sea-cliff.yaml`` into ``folder``."""
    tif = sea_cliff_dem(folder / "sea-cliff.tif")
    origin = _centre(tif)
    bmin, bmax = [-95.0, -115.0, 0.0], [95.0, 115.0, 75.0]
    sxy, gxy = (-30.0, -90.0), (35.0, 80.0)
    zs, zg = _ground(tif, origin, [sxy, gxy])
    start = [sxy[0], sxy[1], round(zs + 6.0, 1)]
    goal = [gxy[0], gxy[1], round(zg + 6.0, 1)]
    comment = """\
A sea cliff near Longyearbyen, Svalbard (synthetic 1 m DEM in UTM zone 33N, sea-cliff.tif, written by
python -m comparisons.terrain_scenes): from 6 m above the beach (~2 m) over a wavy 45 m face at ~70 degrees
with two gullies to 6 m above the plateau (~47 m) beyond the edge. ENU about the DEM's centre, heights taken as
ellipsoidal."""
    text = _scene_text(comment, _TerrainScene("sea-cliff", origin, bmin, bmax, start, goal, clearance=2.0, beta=1.0,
                                              gamma=4.0, tif="sea-cliff.tif"))
    yaml_path = folder / "sea-cliff.yaml"
    yaml_path.write_text(text)
    return tif, yaml_path


def write_hills_scene(folder: Path) -> tuple[Path, Path]:
    """Write ``hills-3arcsec.tif`` and ``hills-3arcsec.yaml`` into ``folder``."""
    tif = hills_3arcsec_dem(folder / "hills-3arcsec.tif")
    origin = _centre(tif)
    bmin, bmax = [-1300.0, -800.0, 250.0], [1300.0, 800.0, 1000.0]
    sxy, gxy = HILLS["plains"]
    zs, zg = _ground(tif, origin, [sxy, gxy])
    start = [sxy[0], sxy[1], round(zs + 50.0)]
    goal = [gxy[0], gxy[1], round(zg + 50.0)]
    comment = """\
A 1.8 km hop over a ridge in rolling hills (synthetic 3 arc-second DEM in EPSG:4326 at 32.7 N, cells of about
93 m x 78 m, int16 with nodata outside the area of interest: hills-3arcsec.tif, written by
python -m comparisons.terrain_scenes). Start and goal 50 m above the ground. ENU about the DEM's centre, heights
taken as ellipsoidal."""
    text = _scene_text(comment, _TerrainScene("hills-3arcsec", origin, bmin, bmax, start, goal, clearance=10.0,
                                              beta=1.0, gamma=0.1, tif="hills-3arcsec.tif"))
    yaml_path = folder / "hills-3arcsec.yaml"
    yaml_path.write_text(text)
    return tif, yaml_path


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=SCENES, help="folder to write into (default: scenes/)")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for write in (write_sea_cliff_scene, write_hills_scene):
        for path in write(args.out):
            print(f"wrote {path} ({path.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
