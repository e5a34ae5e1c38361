"""A DEM's encodings (apf/obstacles/terrain.py): every one rasterio exposes is applied or refused.

Band scale and offset (height = stored * scale + offset), a vertical unit in feet or US survey feet (the band's unit or
a compound CRS's vertical axis), nodata (declared, NaN, a per-dataset mask band, an alpha band) and values that look
like an undeclared nodata, multi-band rasters. Every DEM is written here by rasterio, seeded random terrains in
several CRSs (UTM, EPSG:4326, a local transverse Mercator, a compound CRS in US survey feet), and the ENU vertices are
checked against an independent pyproj + pymap3d chain written in this file. The user's path: ``optplan check`` and
``optplan plan`` on a scene YAML that references the DEM.
"""

from __future__ import annotations

import json
import logging
import math

import numpy as np
import pymap3d
import pyproj
import pytest
import rasterio
import yaml
from affine import Affine
from rasterio.crs import CRS
from rasterio.enums import ColorInterp

from apf.errors import SceneError
from apf.obstacles import terrain as terrain_module
from apf.obstacles.base import ParseContext
from apf.obstacles.terrain import Terrain
from apf.scene import Origin
from optplan.cli import main

FT, FTUS = 0.3048, 1200.0 / 3937.0


# -- the test DEMs ------------------------------------------------------------------------------------------------
# name: (file CRS, its horizontal part for the independent chain, origin lat, lon, cell size in CRS units)
CRSS = {
    "utm": ("EPSG:32633", "EPSG:32633", 60.0, 17.5, 2.0),
    "geographic": ("EPSG:4326", "EPSG:4326", 45.0, 7.0, 2.5e-5),
    "local": ("+proj=tmerc +lat_0=46.2 +lon_0=-1.1 +k=0.9999 +x_0=5000 +y_0=-3000 +ellps=WGS84 +units=m +no_defs",
              None, 46.21, -1.08, 2.0),
    "compound-ftUS": ("EPSG:2222+6360", "EPSG:2222", 33.4, -110.6, 6.0),
    "geographic-3d": ("EPSG:4979", "EPSG:4326", -33.9, 151.2, 2.5e-5),
    "depth": ("EPSG:32633+5715", "EPSG:32633", 60.0, 17.5, 2.0),
}
ROWS, COLS = 40, 36


def terrain_heights(rng: np.random.Generator, rows: int = ROWS, cols: int = COLS) -> np.ndarray:
    """A seeded random terrain in metres (rows north to south): a ridge across the middle, random waves, noise."""
    y, x = np.mgrid[0:rows, 0:cols] / np.array([rows, cols])[:, None, None]
    z = 120.0 + 25.0 * np.exp(-((y - 0.5) / 0.15) ** 2)
    for _ in range(4):
        k = rng.uniform(1, 4, 2)
        z += rng.uniform(0.5, 3.0) * np.sin(2 * np.pi * (k[0] * x + k[1] * y) + rng.uniform(0, 2 * np.pi))
    return z + rng.normal(0.0, 0.2, z.shape)


def grid_transform(crs_name: str, rows: int = ROWS, cols: int = COLS, cell: float | None = None) -> Affine:
    """A north-up geotransform centred on the CRS case's origin."""
    crs, horizontal, lat, lon, default_cell = CRSS[crs_name]
    cell = default_cell if cell is None else cell
    h = pyproj.CRS(horizontal or crs)
    e0, n0 = pyproj.Transformer.from_crs("EPSG:4326", h, always_xy=True).transform(lon, lat)
    return Affine(cell, 0.0, e0 - cols * cell / 2, 0.0, -cell, n0 + rows * cell / 2)


def write(path, stored: np.ndarray, crs_name: str = "utm", **options):
    """A GeoTIFF of ``stored`` (its dtype), with the band's ``scale``, ``offset`` and ``units`` set through rasterio;
    options also ``nodata``, ``mask`` (a per-dataset mask band), ``extra_bands``, ``alpha`` (an alpha band's values)
    and ``transform``."""
    stored = np.asarray(stored)
    rows, cols = stored.shape
    scale, offset, units = options.get("scale", 1.0), options.get("offset", 0.0), options.get("units")
    nodata, mask, alpha = options.get("nodata"), options.get("mask"), options.get("alpha")
    extra_bands = options.get("extra_bands", ())
    count = 1 + len(extra_bands) + (alpha is not None)
    profile = {"driver": "GTiff", "height": rows, "width": cols, "count": count, "dtype": stored.dtype.name,
               "crs": CRS.from_user_input(CRSS[crs_name][0]),
               "transform": options.get("transform") or grid_transform(crs_name, rows, cols)}
    if nodata is not None:
        profile["nodata"] = nodata
    if alpha is not None:
        profile["alpha"] = "YES"
    with rasterio.open(path, "w", **profile) as dst:
        dst.scales = (scale,) * count
        dst.offsets = (offset,) * count
        if units is not None:
            dst.units = (units,) * count
        dst.write(stored, 1)
        for k, band in enumerate(extra_bands):
            dst.write(np.asarray(band, dtype=stored.dtype), 2 + k)
        if alpha is not None:
            dst.write(np.asarray(alpha, dtype=stored.dtype), count)
            dst.colorinterp = [ColorInterp.gray] * (count - 1) + [ColorInterp.alpha]
        if mask is not None:
            dst.write_mask(mask)
    return path


def origin_of(crs_name: str, alt: float = 0.0) -> Origin:
    _, _, lat, lon, _ = CRSS[crs_name]
    return Origin(lat, lon, alt)


def half_extent_m(crs_name: str) -> float:
    """Half the smaller side of the test DEM, about, in metres."""
    crs, horizontal, lat, _, cell = CRSS[crs_name]
    h = pyproj.CRS(horizontal or crs)
    unit = h.axis_info[0].unit_conversion_factor
    if h.is_geographic:                                   # degrees: the east-west side is the shorter
        return 0.5 * min(ROWS * cell * 111_000.0, COLS * cell * 111_000.0 * math.cos(math.radians(lat)))
    return 0.5 * min(ROWS, COLS) * cell * unit


def context(folder, crs_name: str = "utm", *, alt: float = 0.0, span: float = 0.55, zlim=(-100.0, 300.0),
            key: str = "obstacles[0]") -> ParseContext:
    """Bounds over ``span`` of the DEM's half extent about its centre."""
    h = span * half_extent_m(crs_name)
    return ParseContext(source=str(folder / "scene.yaml"), key=key, dimension=3, beta=1.0, gamma=4.0,
                        base_dir=folder, origin=origin_of(crs_name, alt),
                        bounds_min=np.array([-h, -h, zlim[0]]), bounds_max=np.array([h, h, zlim[1]]))


def load(folder, file="dem.tif", crs_name="utm", **kw) -> Terrain:
    terrain_module._LOADED.clear()
    return Terrain.from_dict({"type": "terrain", "file": file}, context(folder, crs_name, **kw))


def refused(folder, file="dem.tif", crs_name="utm", **kw) -> SceneError:
    with pytest.raises(SceneError) as e:
        load(folder, file, crs_name, **kw)
    return e.value


def independent_enu(path, crs_name: str, metres: np.ndarray, window, origin: Origin) -> np.ndarray:
    """The window's vertices in ENU by an own chain: cell centre -> (pyproj, the file's horizontal CRS) WGS84 ->
    (pymap3d) ENU, with the heights ``metres`` (the real ground, computed by the test)."""
    r0, c0, rows, cols = window
    with rasterio.open(path) as src:
        T = src.transform
    crs, horizontal, *_ = CRSS[crs_name]
    to_geo = pyproj.Transformer.from_crs(pyproj.CRS(horizontal or crs), "EPSG:4326", always_xy=True)
    r, c = np.mgrid[r0:r0 + rows, c0:c0 + cols]
    e = T.c + T.a * (c + 0.5) + T.b * (r + 0.5)
    n = T.f + T.d * (c + 0.5) + T.e * (r + 0.5)
    lon, lat = to_geo.transform(e, n)
    x, y, z = pymap3d.geodetic2enu(lat, lon, metres[r, c], origin.lat, origin.lon, origin.alt)
    return np.stack([x, y, z], axis=-1)


# -- scale, offset, unit ------------------------------------------------------------------------------------------
# (dtype, scale, offset, band unit, metres per unit of the decoded value)
ENCODINGS = {
    "plain": ("float32", 1.0, 0.0, None, 1.0),
    "scale-10-int16": ("int16", 10.0, 0.0, None, 1.0),
    "offset-15": ("float32", 1.0, 15.0, None, 1.0),
    "scale-0.1-offset-minus-20-uint16": ("uint16", 0.1, -20.0, "m", 1.0),
    "feet": ("float32", 1.0, 0.0, "ft", FT),
    "us-survey-feet-scaled": ("int32", 0.01, 30.0, "US survey foot", FTUS),
    "negative-scale": ("int16", -0.5, 400.0, "metre", 1.0),
}


def encode(real_m: np.ndarray, dtype: str, scale: float, offset: float, factor: float) -> tuple[np.ndarray, np.ndarray]:
    """Stored values for real heights (metres) and the real heights they decode to exactly (after rounding)."""
    stored = (real_m / factor - offset) / scale
    if np.dtype(dtype).kind in "iu":
        stored = np.round(stored)
    stored = stored.astype(dtype)
    return stored, (stored.astype(np.float64) * scale + offset) * factor


@pytest.mark.parametrize("crs_name", ["utm", "geographic", "local", "geographic-3d"])
@pytest.mark.parametrize("encoding", list(ENCODINGS))
def test_heights_are_decoded_and_placed_in_enu(tmp_path, crs_name, encoding):
    dtype, scale, offset, unit, factor = ENCODINGS[encoding]
    seed = sorted(ENCODINGS).index(encoding) * 10 + sorted(CRSS).index(crs_name)
    stored, real = encode(terrain_heights(np.random.default_rng(seed)), dtype, scale, offset, factor)
    path = write(tmp_path / "dem.tif", stored, crs_name, scale=scale, offset=offset, units=unit)
    if crs_name == "geographic-3d" and factor != 1.0:        # feet against the CRS's ellipsoidal height in metres
        assert "CRS's vertical axis is in metre" in str(refused(tmp_path, crs_name=crs_name))
        return
    alt = float(np.random.default_rng(seed).uniform(-30, 60))
    t = load(tmp_path, crs_name=crs_name, alt=alt)
    want = independent_enu(path, crs_name, real, t.dem.window, origin_of(crs_name, alt))
    np.testing.assert_allclose(t.dem.xyz, want, atol=1e-6)
    r0, c0, rows, cols = t.dem.window
    window_real = real[r0:r0 + rows, c0:c0 + cols]
    info = t.describe()
    assert info["height_range_m"] == pytest.approx([window_real.min(), window_real.max()])
    assert info["height_scale"] == scale and info["height_offset"] == offset
    json.dumps(info)


def test_a_compound_crs_in_us_survey_feet(tmp_path):
    """EPSG:2222+6360: horizontal in international feet, heights (NAVD88) in US survey feet, said by the CRS alone."""
    stored, real = encode(terrain_heights(np.random.default_rng(7)), "float32", 1.0, 0.0, FTUS)
    path = write(tmp_path / "dem.tif", stored, "compound-ftUS")
    with rasterio.open(path) as src:
        assert pyproj.CRS.from_wkt(src.crs.to_wkt()).is_compound
    t = load(tmp_path, crs_name="compound-ftUS")
    want = independent_enu(path, "compound-ftUS", real, t.dem.window, origin_of("compound-ftUS"))
    np.testing.assert_allclose(t.dem.xyz, want, atol=1e-6)
    assert "US survey foot" in t.describe()["vertical_unit"]


def test_a_vertical_axis_pointing_down_is_refused(tmp_path):
    write(tmp_path / "dem.tif", terrain_heights(np.random.default_rng(7)).astype("float32"), "depth")
    e = refused(tmp_path, crs_name="depth")
    assert "points down" in str(e) and "depth" in str(e).lower()


@pytest.mark.parametrize("turn_deg", [17.0, -40.0, 90.0])
def test_a_rotated_geotransform(tmp_path, turn_deg):
    """A grid turned against the CRS's axes (GDAL's rotation terms): cells placed by the whole affine transform."""
    stored, real = encode(terrain_heights(np.random.default_rng(int(turn_deg) + 50)), "int16", 0.1, 0.0, 1.0)
    T0 = grid_transform("utm")
    centre = (T0.c + T0.a * COLS / 2, T0.f + T0.e * ROWS / 2)
    T = Affine.translation(*centre) @ Affine.rotation(turn_deg) @ Affine.translation(-centre[0], -centre[1]) @ T0
    path = write(tmp_path / "dem.tif", stored, scale=0.1, transform=T)
    t = load(tmp_path, span=0.4)
    np.testing.assert_allclose(t.dem.xyz, independent_enu(path, "utm", real, t.dem.window, origin_of("utm")),
                               atol=1e-6)


def test_a_compound_crs_and_a_scaled_band_in_feet(tmp_path):
    stored, real = encode(terrain_heights(np.random.default_rng(8)), "int16", 0.5, 100.0, FTUS)
    path = write(tmp_path / "dem.tif", stored, "compound-ftUS", scale=0.5, offset=100.0, units="ftUS")
    t = load(tmp_path, crs_name="compound-ftUS")
    np.testing.assert_allclose(t.dem.xyz, independent_enu(path, "compound-ftUS", real, t.dem.window,
                                                          origin_of("compound-ftUS")), atol=1e-6)


@pytest.mark.parametrize("crs_name", ["utm", "geographic"])
def test_scaled_and_plain_dems_give_the_same_ground(tmp_path, crs_name):
    rng = np.random.default_rng(11)
    stored = np.round(terrain_heights(rng) / 10.0).astype("int16")
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    write(tmp_path / "a" / "dem.tif", (stored * 10.0).astype("float32"), crs_name)
    write(tmp_path / "b" / "dem.tif", stored, crs_name, scale=10.0)
    plain, scaled = load(tmp_path / "a", crs_name=crs_name), load(tmp_path / "b", crs_name=crs_name)
    h = 0.5 * half_extent_m(crs_name)
    xy = rng.uniform(-h, h, (500, 2))
    np.testing.assert_allclose(scaled.height(xy), plain.height(xy), atol=1e-9)
    P = np.column_stack([xy, rng.uniform(100, 200, 500)])
    np.testing.assert_allclose(Terrain.distance([scaled], P), Terrain.distance([plain], P), atol=1e-9)


@pytest.mark.parametrize("unit", ["furlong", "km", "degC", "yards", "m/s", "dm", "unknown"])
def test_an_unknown_vertical_unit_is_refused_naming_it(tmp_path, unit):
    write(tmp_path / "dem.tif", terrain_heights(np.random.default_rng(1)).astype("float32"), units=unit)
    e = refused(tmp_path)
    assert e.key == "obstacles[0].file" and unit in str(e) and "dem.tif" in str(e) and "unit" in str(e)


def test_a_band_unit_that_contradicts_the_crs_is_refused(tmp_path):
    write(tmp_path / "dem.tif", terrain_heights(np.random.default_rng(2)).astype("float32"), "compound-ftUS",
          units="metre")
    e = refused(tmp_path, crs_name="compound-ftUS")
    assert "metre" in str(e) and "US survey foot" in str(e)


@pytest.mark.parametrize("scale, offset", [(0.0, 0.0), (float("nan"), 0.0), (1.0, float("inf")),
                                           (float("inf"), 0.0), (1.0, float("nan"))])
def test_an_unusable_scale_or_offset_is_refused(tmp_path, scale, offset):
    write(tmp_path / "dem.tif", np.full((ROWS, COLS), 100, "int16"), scale=scale, offset=offset)
    with rasterio.open(tmp_path / "dem.tif") as src:
        if (src.scales[0], src.offsets[0]) == (1.0, 0.0):
            pytest.skip("GDAL did not keep this scale/offset")
    e = refused(tmp_path)
    assert "scale" in str(e) or "offset" in str(e)


def test_horizontal_feet_without_a_vertical_unit_warns(tmp_path, caplog):
    write(tmp_path / "dem.tif", terrain_heights(np.random.default_rng(3)).astype("float32"), "compound-ftUS")
    with rasterio.open(tmp_path / "dem.tif", "r+") as dst:      # drop the vertical CRS: only the feet grid is left
        dst.crs = CRS.from_user_input("EPSG:2222")
        dst.units = ("",)
    with caplog.at_level(logging.WARNING, logger="apf.obstacles.terrain"):
        t = load(tmp_path, crs_name="compound-ftUS")
    assert "metre" in t.describe()["vertical_unit"] and "not stated" in t.describe()["vertical_unit"]
    assert any("feet" in r.getMessage() or "foot" in r.getMessage() for r in caplog.records)


# -- nodata and undeclared nodata ---------------------------------------------------------------------------------
def _inside_and_rim(folder, crs_name="utm"):
    """A cell well inside the bounds and one in the window's rim outside them (raster row, col)."""
    write(folder / "probe.tif", terrain_heights(np.random.default_rng(0)).astype("float32"), crs_name)
    t = load(folder, "probe.tif", crs_name)
    r0, c0, rows, cols = t.dem.window
    return (r0 + rows // 2, c0 + cols // 2), (r0, c0)


@pytest.mark.parametrize("crs_name", ["utm", "geographic"])
def test_a_nan_nodata_inside_the_bounds_is_refused_and_in_the_rim_drops_triangles(tmp_path, crs_name):
    inside, rim = _inside_and_rim(tmp_path, crs_name)
    z = terrain_heights(np.random.default_rng(4)).astype("float32")
    for declared in (float("nan"), None):                # NaN declared as nodata, and NaN undeclared
        holed = z.copy()
        holed[inside] = np.nan
        write(tmp_path / "dem.tif", holed, crs_name, nodata=declared)
        e = refused(tmp_path, crs_name=crs_name)
        assert f"row {inside[0]}, col {inside[1]}" in str(e) and "nodata" in str(e)
        rimmed = z.copy()
        rimmed[rim] = np.nan
        write(tmp_path / "dem.tif", rimmed, crs_name, nodata=declared)
        t = load(tmp_path, crs_name=crs_name)
        assert not t.dem.valid[0, 0] and t.dem.valid.sum() == t.dem.valid.size - 1
        assert t.describe()["nodata"] == (None if declared is None else "nan")
        json.dumps(t.describe(), allow_nan=False)


@pytest.mark.parametrize("where", ["inside", "rim"])
def test_a_mask_band_counts_like_nodata(tmp_path, where):
    inside, rim = _inside_and_rim(tmp_path)
    cell = inside if where == "inside" else rim
    mask = np.full((ROWS, COLS), 255, np.uint8)
    mask[cell] = 0
    write(tmp_path / "dem.tif", terrain_heights(np.random.default_rng(5)).astype("float32"), mask=mask)
    if where == "inside":
        assert f"row {cell[0]}, col {cell[1]}" in str(refused(tmp_path))
    else:
        assert load(tmp_path).dem.valid.sum() == load(tmp_path).dem.valid.size - 1


def test_an_alpha_band_counts_like_nodata_and_is_the_only_second_band_taken(tmp_path):
    inside, rim = _inside_and_rim(tmp_path)
    z = np.round(terrain_heights(np.random.default_rng(6)) * 10).astype("uint16")
    alpha = np.full((ROWS, COLS), 65535, np.uint16)
    alpha[inside] = 0
    write(tmp_path / "dem.tif", z, scale=0.1, alpha=alpha)
    assert f"row {inside[0]}, col {inside[1]}" in str(refused(tmp_path))
    alpha[inside], alpha[rim] = 65535, 0
    write(tmp_path / "dem.tif", z, scale=0.1, alpha=alpha)
    t = load(tmp_path)
    assert t.dem.valid.sum() == t.dem.valid.size - 1
    assert t.describe()["height_range_m"][1] == pytest.approx(z.max() * 0.1, abs=2.0)


def test_an_alpha_band_gdal_does_not_use_as_a_mask_is_refused(tmp_path):
    z = terrain_heights(np.random.default_rng(6)).astype("float32")        # float alpha: GDAL ignores it as a mask
    write(tmp_path / "dem.tif", z, alpha=np.where(np.arange(COLS)[None, :] < 3, 0.0, 255.0) + 0 * z)
    e = refused(tmp_path)
    assert "2 bands" in str(e) and "alpha" in str(e)


@pytest.mark.parametrize("bands", [2, 3, 4])
def test_a_multi_band_raster_is_refused_saying_so(tmp_path, bands):
    z = terrain_heights(np.random.default_rng(bands)).astype("float32")
    write(tmp_path / "dem.tif", z, extra_bands=tuple(z * (k + 2) for k in range(bands - 1)))
    e = refused(tmp_path)
    assert f"{bands} bands" in str(e) and "band 1" in str(e) and "gdal_translate -b 1" in str(e)


SENTINELS = [-3.4028235e38, 3.4028235e38, -9999.0, -32768.0, 32767.0, -1e10, 1e20, float("inf"), float("-inf"),
             9001.0, -501.0]


@pytest.mark.parametrize("value", SENTINELS)
@pytest.mark.parametrize("where", ["inside", "rim"])
def test_an_undeclared_nodata_is_refused_naming_the_cell_and_value(tmp_path, value, where):
    inside, rim = _inside_and_rim(tmp_path)
    cell = inside if where == "inside" else rim
    z = terrain_heights(np.random.default_rng(9)).astype("float32")
    z[cell] = value
    write(tmp_path / "dem.tif", z)
    e = refused(tmp_path)
    msg = str(e)
    assert e.key == "obstacles[0].file" and "dem.tif" in msg
    assert f"row {cell[0]}, col {cell[1]}" in msg and "undeclared nodata" in msg
    assert f"{np.float32(value):g}" in msg
    assert "-500" in msg and "9000" in msg


@pytest.mark.parametrize("dtype, value", [("int16", -32768), ("int16", 32767), ("int16", -9999), ("uint16", 65535),
                                          ("int32", -2147483648)])
def test_integer_sentinels_without_a_declared_nodata(tmp_path, dtype, value):
    inside, _ = _inside_and_rim(tmp_path)
    z = np.round(terrain_heights(np.random.default_rng(10))).astype(dtype)
    z[inside] = value
    write(tmp_path / "dem.tif", z)
    msg = str(refused(tmp_path))
    assert f"row {inside[0]}, col {inside[1]}" in msg and str(value) in msg and "undeclared nodata" in msg


def test_the_same_sentinel_declared_is_nodata(tmp_path):
    _, rim = _inside_and_rim(tmp_path)
    z = np.round(terrain_heights(np.random.default_rng(12))).astype("int16")
    z[rim] = -32768
    write(tmp_path / "dem.tif", z, nodata=-32768)
    assert load(tmp_path).dem.valid.sum() == load(tmp_path).dem.valid.size - 1


@pytest.mark.parametrize("stored, scale, offset, unit", [(5000, 10.0, 0.0, None), (30000, 1.0, 0.0, "ft"),
                                                         (-600, 1.0, 0.0, None), (100, 1.0, -800.0, "m"),
                                                         (2000, 1.0, 8000.0, None)])
def test_plausible_range_applies_after_decoding(tmp_path, stored, scale, offset, unit):
    inside, _ = _inside_and_rim(tmp_path)
    factor = FT if unit == "ft" else 1.0
    z = np.full((ROWS, COLS), round((100.0 / factor - offset) / scale), "int32")     # 100 m elsewhere
    z[inside] = stored
    write(tmp_path / "dem.tif", z, scale=scale, offset=offset, units=unit)
    msg = str(refused(tmp_path, zlim=(-2000.0, 12000.0)))
    assert f"row {inside[0]}, col {inside[1]}" in msg and str(stored) in msg


@pytest.mark.parametrize("low, high", [(-499.0, 8999.0), (-430.0, 8848.0)])
def test_real_extremes_on_earth_are_kept(tmp_path, low, high):
    rng = np.random.default_rng(13)
    z = rng.uniform(low, high, (ROWS, COLS)).astype("float32")
    z[ROWS // 2, COLS // 2], z[ROWS // 2 + 1, COLS // 2] = low, high
    write(tmp_path / "dem.tif", z)
    t = load(tmp_path, zlim=(-1000.0, 10000.0))
    assert t.describe()["height_range_m"] == pytest.approx([low, high], abs=1e-3)


def test_random_hostile_sentinels(tmp_path):
    """Seeded: a random sentinel (a dtype's extreme or a usual nodata value) at a random cell of the window, random
    dtypes and encodings; refused exactly when it decodes outside -500 .. 9000 m (computed here)."""
    write(tmp_path / "probe.tif", terrain_heights(np.random.default_rng(0)).astype("float32"))
    r0, c0, rows, cols = load(tmp_path, "probe.tif").dem.window
    rng = np.random.default_rng(2024)
    outcomes = set()
    for k in range(16):
        dtype, scale, offset, unit, factor = ENCODINGS[rng.choice(sorted(ENCODINGS))]
        stored, _ = encode(terrain_heights(rng), dtype, scale, offset, factor)
        info = np.iinfo(dtype) if np.dtype(dtype).kind in "iu" else np.finfo(dtype)
        candidates = [v for v in (info.min, info.max, -9999, -32768, 32767, 65535) if info.min <= v <= info.max]
        bad = stored.dtype.type(rng.choice(candidates))
        cell = (int(rng.integers(r0, r0 + rows)), int(rng.integers(c0, c0 + cols)))
        stored[cell] = bad
        write(tmp_path / f"h{k}.tif", stored, scale=scale, offset=offset, units=unit)
        metres = (float(bad) * scale + offset) * factor
        if -500.0 <= metres <= 9000.0:
            t = load(tmp_path, f"h{k}.tif", zlim=(-1000.0, 10000.0))
            assert t.dem.heights[cell[0] - r0, cell[1] - c0] == pytest.approx(metres)
            outcomes.add("kept")
        else:
            msg = str(refused(tmp_path, f"h{k}.tif"))
            assert f"row {cell[0]}, col {cell[1]}" in msg and "undeclared nodata" in msg, (k, msg)
            outcomes.add("refused")
    assert outcomes == {"kept", "refused"}


# -- the user's path ----------------------------------------------------------------------------------------------
def _scene(folder, dem: str, start_z: float, goal_z: float, crs_name: str = "utm") -> str:
    h = 0.45 * half_extent_m(crs_name)
    _, _, lat, lon, _ = CRSS[crs_name]
    data = {"name": "encoded", "dimension": 3, "origin": {"lat": lat, "lon": lon, "alt": 0.0},
            "bounds": {"min": [-h, -h, 80.0], "max": [h, h, 200.0]},
            "start": [0.0, -0.8 * h, start_z], "goal": [0.0, 0.8 * h, goal_z], "clearance": 3.0,
            "field": {"beta": 1.0, "gamma": 4.0}, "obstacles": [{"type": "terrain", "file": dem}]}
    path = folder / f"{dem}.yaml"
    path.write_text(yaml.safe_dump(data))
    return str(path)


@pytest.fixture(scope="module")
def encoded_scenes(tmp_path_factory):
    """The same ground several ways: plain float32; height/10 with a band scale of 10 (float32, and int16 against
    its own plain copy); height - 15 with an offset of 15. A ridge between start and goal."""
    folder = tmp_path_factory.mktemp("encoded")
    real = terrain_heights(np.random.default_rng(21))
    write(folder / "plain.tif", real.astype("float32"))
    write(folder / "scaled.tif", (real / 10.0).astype("float32"), scale=10.0)
    write(folder / "offset.tif", (real - 15.0).astype("float32"), offset=15.0)
    tenths = np.round(real / 10.0).astype("int16")
    write(folder / "int16.tif", tenths, scale=10.0)
    write(folder / "int16-plain.tif", (tenths * 10.0).astype("float32"))
    return folder, (real / 10.0).astype("float32").astype(np.float64) * 10.0      # what scaled.tif holds


def test_check_reports_the_same_terrain_height_range(encoded_scenes, capsys):
    folder, real = encoded_scenes
    ranges = {}
    for dem in ("plain.tif", "scaled.tif", "offset.tif", "int16.tif", "int16-plain.tif"):
        assert main(["check", _scene(folder, dem, 160.0, 160.0), "--json"]) == 0
        (terrain,) = json.loads(capsys.readouterr().out)["obstacle_details"]
        ranges[dem] = terrain["height_range_m"]
    assert ranges["scaled.tif"] == pytest.approx(ranges["plain.tif"], abs=1e-4)
    assert ranges["offset.tif"] == pytest.approx(ranges["plain.tif"], abs=1e-4)
    assert ranges["int16.tif"] == ranges["int16-plain.tif"]
    assert 100 < ranges["plain.tif"][0] < ranges["plain.tif"][1] <= real.max() + 1e-4


def test_check_refuses_an_undeclared_nodata_with_exit_2(tmp_path, capsys):
    inside, _ = _inside_and_rim(tmp_path)
    z = terrain_heights(np.random.default_rng(22)).astype("float32")
    z[inside] = -3.4028235e38
    write(tmp_path / "bad.tif", z)
    scene = _scene(tmp_path, "bad.tif", 160.0, 160.0)
    assert main(["check", scene]) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and scene in err and "obstacles[0].file" in err and "bad.tif" in err
    assert "undeclared nodata" in err
    assert main(["plan", scene, "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out" / "setpoints.csv").exists()


def test_plan_over_a_scaled_dem_keeps_the_clearance_from_the_real_ground(encoded_scenes, tmp_path, capsys):
    """`optplan plan` on the scale-10-style DEM: every setpoint is above the real ground (an own interpolation of
    the real heights, placed by the own chain) and farther than the clearance from every real vertex."""
    from scipy.interpolate import LinearNDInterpolator

    folder, real = encoded_scenes
    scene = _scene(folder, "scaled.tif", 146.0, 146.0)
    out = tmp_path / "out"
    assert main(["plan", scene, "--out", str(out), "--json", "--no-plot"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["success"]
    table = np.loadtxt(out / "setpoints.csv", delimiter=",", skiprows=1)
    P = table[:, 1:4]
    V = independent_enu(folder / "scaled.tif", "utm", real, (0, 0, ROWS, COLS), origin_of("utm")).reshape(-1, 3)
    ground = LinearNDInterpolator(V[:, :2], V[:, 2])(P[:, :2])
    assert np.all(np.isfinite(ground)) and np.all(P[:, 2] > ground)
    nearest = np.min(np.linalg.norm(P[:, None, :] - V[None, :, :], axis=2), axis=1)
    assert nearest.min() >= 3.0 - 1e-6
    assert P[:, 2].max() > real.max() - 5.0           # it climbed over the ridge (about 148 m), not through it


@pytest.mark.parametrize("n", [2, 3])
@pytest.mark.parametrize("encoding", ["negative-scale", "us-survey-feet-scaled", "scale-10-int16"])
def test_decimate_takes_the_highest_decoded_height(tmp_path, n, encoding):
    """With decimate the block maxima are of the decoded heights (a negative scale turns the stored maximum into the
    least height): the same surface as the plain DEM holding the decoded heights."""
    dtype, scale, offset, unit, factor = ENCODINGS[encoding]
    stored, real = encode(terrain_heights(np.random.default_rng(n)), dtype, scale, offset, factor)
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    write(tmp_path / "a" / "dem.tif", real.astype("float64"))
    write(tmp_path / "b" / "dem.tif", stored, scale=scale, offset=offset, units=unit)
    ctx_a, ctx_b = context(tmp_path / "a"), context(tmp_path / "b")
    terrain_module._LOADED.clear()
    plain = Terrain.from_dict({"type": "terrain", "file": "dem.tif", "decimate": n}, ctx_a)
    coded = Terrain.from_dict({"type": "terrain", "file": "dem.tif", "decimate": n}, ctx_b)
    np.testing.assert_allclose(coded.dem.heights, plain.dem.heights, atol=1e-9)
    r0, c0, rows, cols = coded.dem.window
    block = real[r0 + n:r0 + 2 * n, c0 + n:c0 + 2 * n]
    assert coded.dem.heights[1, 1] >= block.max() - 1e-9
