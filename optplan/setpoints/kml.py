"""Google Earth's KML and KMZ (``optplan export DIR --format kml|kmz``, and ``mission.kmz`` in every survey
folder): a picture of the flight, never flown. Written with simplekml; the formats ``kml`` and ``kmz`` of
:data:`optplan.setpoints.formats.FORMATS`.

What is in it: one ``Document``, a ``Folder`` per kind.

- **Track**: the setpoints' positions as a ``LineString``, one per flight (each flight of a split survey), decimated
  by Ramer-Douglas-Peucker (:func:`optplan.setpoints.mission.decimate`: every setpoint within
  :attr:`KmlSettings.tolerance_m` of the line, at most :attr:`KmlSettings.max_points` vertices, the tolerance
  doubled until so): a 30-minute flight at 50 Hz is a few thousand vertices, not 90,000. Every vertex *is* a setpoint
  of the export's own (already checked by :func:`optplan.setpoints.check_flyable`): the picture never shows a track
  that is not the one flown.
- **Places**: *Home*, the take-off point on the ground (``plannedHomePosition`` of ``mission.plan``,
  :func:`optplan.setpoints.mission.mission_datum`), *Take-off* (the first setpoint, t = 0) and *Goal* (the last).
- **Photos** (a survey): a placemark per photo, named as in ``geo.txt`` (``photo_0001.jpg``..., numbered on across
  the flights), at the camera's position; its ``TimeStamp`` is the photo's time on the setpoints' clock counted from
  the fixed epoch :data:`EPOCH` (2000-01-01T00:00:00Z: a plan has no real date; each flight's clock starts there,
  and the description gives the time in seconds); its heading, the camera's in degrees clockwise from north (the
  ENU yaw of ``photos.csv`` turned to the compass: ``yaw_deg`` of ``photos.csv``), turns its icon
  (``IconStyle/heading``) and its ``Camera`` (heading, tilt ``90 + pitch``: 90 level, 60 at 30 degrees down, roll
  0), so that Google Earth's "fly to" looks where the photo looks.
- **Target**: the outline of the survey's target as a polygon
  (:func:`optplan.photogrammetry.view.target_outline`).

**Altitudes.** Every coordinate is written with ``altitudeMode`` ``absolute``, which Google Earth reads as metres
above mean sea level (its EGM96 geoid), not above the WGS84 ellipsoid. ENU points are converted about the scene's
origin to latitude, longitude and ellipsoidal height (:meth:`optplan.setpoints.mission.Home.geodetic`, exact); where
the origin gives the geoid's height (``origin.geoid_height_m``, EGM96) the altitude is the ellipsoidal height less
it: above mean sea level, as ``mission.plan``'s altitudes and ``photos.csv``'s ``alt_msl_m`` (``altitude_datum``
``msl``). Where the origin gives none, the altitude is the height in the scene's own vertical datum (``origin.alt``'s,
taken as ellipsoidal height: ``altitude_datum`` ``scene``), written ``absolute`` as well, and the document's
description and the log say so: that is right when the terrain's heights are in fact above mean sea level (most
published DEMs) and off by the geoid's undulation there (tens of metres; -107..+86 m over the Earth) when they are
truly ellipsoidal. Not ``relativeToGround`` nor ``clampToGround``: those hang the picture from Google's terrain,
which is not the DEM the flight was planned and judged over (a track 3 m from the rock would be drawn wherever
Google's terrain puts it). Google's terrain may still differ from the DEM: where it does, the track seems to float
or dip into Google's ground; the clearance was judged on the scene, never on Google's terrain.

The document's ``ExtendedData`` records ``generator`` (``optplan``) and ``altitude_datum``. An existing file at the
path is replaced only when it is a KML or KMZ optplan wrote (:func:`check_replaceable`), never a file of the user's.
"""

from __future__ import annotations

import logging
import math
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any
from xml.etree import ElementTree

import numpy as np

from optplan._io import atomic_write
from optplan.errors import InputError
from optplan.setpoints.formats import Export, Format, SurveyView

if TYPE_CHECKING:
    from optplan.setpoints.mission import Home

__all__ = ["write_kml", "KmlSettings", "check_replaceable", "kml_datum", "KmlDatum", "EPOCH", "GENERATOR",
           "KML_NAMESPACE", "FORMAT", "KMZ"]

log = logging.getLogger(__name__)

EPOCH = datetime(2000, 1, 1, tzinfo=UTC)
"""The instant a flight's clock starts at in the KML's ``TimeStamp`` elements (a plan has no real date)."""
GENERATOR = "optplan"
"""The ``generator`` of the document's ``ExtendedData``: how a KML optplan wrote is told from a user's file."""
KML_NAMESPACE = "http://www.opengis.net/kml/2.2"
_NS = "{" + KML_NAMESPACE + "}"
_MAX_EXISTING_BYTES = 256 * 2 ** 20
"""An existing file larger than this is not read to tell whether optplan wrote it (it is refused)."""
_PHOTO_OFFSET_M = 1.0
_ICONS = "http://maps.google.com/mapfiles/kml/"
_TRACK_COLOURS = ("ff00ffff", "ffff00ff", "ffffff00", "ff0080ff", "ff00ff00")
"""aabbggrr: yellow, magenta, cyan, orange, green (a flight each, in turn)."""


@dataclass(frozen=True)
class KmlSettings:
    """How the track is drawn."""

    tolerance_m: float = 0.05
    """Every setpoint lies within this of the drawn track, m (Ramer-Douglas-Peucker), unless that takes more than
    :attr:`max_points` vertices."""
    max_points: int = 20_000
    """Most vertices of a flight's track (the tolerance is doubled until it takes no more)."""

    def __post_init__(self) -> None:
        if not (math.isfinite(self.tolerance_m) and self.tolerance_m > 0):
            raise InputError("KmlSettings", "tolerance_m", self.tolerance_m, "must be a finite distance > 0 m")
        if not (isinstance(self.max_points, int) and self.max_points >= 2):
            raise InputError("KmlSettings", "max_points", self.max_points, "must be a whole number >= 2")


@dataclass(frozen=True)
class KmlDatum:
    """What the KML's ``absolute`` altitudes are (module docstring, *Altitudes*)."""

    name: str
    """``"msl"`` (above mean sea level: the ellipsoidal height less the geoid's height) or ``"scene"`` (the height
    in the scene's own vertical datum, taken as ellipsoidal: no geoid known)."""
    offset_m: float
    """An altitude is the ellipsoidal height less this, m (the geoid's height ``N``, or 0)."""

    @property
    def msl(self) -> bool:
        return self.name == "msl"

    def describe(self) -> str:
        """What the altitudes are, for the document's description."""
        if self.msl:
            return ("Altitudes are absolute, metres above mean sea level as Google Earth reads them (EGM96): the "
                    f"WGS84 ellipsoidal height of each point less the geoid's height {self.offset_m:g} m at the "
                    "scene's origin (origin.geoid_height_m), as mission.plan's altitudes and photos.csv's alt_msl_m.")
        return ("WARNING: the scene's origin gives no geoid height (origin.geoid_height_m), so the altitudes are the "
                "heights in the scene's own vertical datum (origin.alt's, taken as ellipsoidal height), written "
                "absolute, which Google Earth reads as above mean sea level: right if the terrain's heights are in "
                "fact above mean sea level (most DEMs), off by the geoid's undulation there (tens of metres) if they "
                "are ellipsoidal. Give origin.geoid_height_m (EGM96) for altitudes above mean sea level.")


def kml_datum(home: Home) -> KmlDatum:
    """The datum of the KML's altitudes about the origin ``home`` (module docstring, *Altitudes*)."""
    if home.geoid_height_m is not None:
        return KmlDatum("msl", float(home.geoid_height_m))
    return KmlDatum("scene", 0.0)


def check_replaceable(path: str | Path) -> None:
    """Refuse to write over an existing file at ``path`` that is not a KML or KMZ optplan wrote.

    Raises
    ------
    InputError
        ``path`` is a folder, or a file (a link to one included) that is not an optplan KML/KMZ (its document's
        ``ExtendedData`` names :data:`GENERATOR`): it is left as it is.
    """
    path = Path(path)
    if not (path.exists() or path.is_symlink()):
        return
    if not _ours(path):
        raise InputError("command line", "--out", str(path), "exists and is not a KML or KMZ that optplan wrote: it "
                         "is not replaced; remove it or choose another --out")


def _ours(path: Path) -> bool:
    try:
        if path.is_symlink() or not path.is_file() or path.stat().st_size > _MAX_EXISTING_BYTES:
            return False
        if zipfile.is_zipfile(path):
            with zipfile.ZipFile(path) as z:
                if z.getinfo("doc.kml").file_size > _MAX_EXISTING_BYTES:
                    return False
                data = z.read("doc.kml")
        else:
            data = path.read_bytes()
        root = ElementTree.fromstring(data)
    except (OSError, KeyError, zipfile.BadZipFile, ElementTree.ParseError, ValueError):
        return False
    for item in root.iter(f"{_NS}Data"):
        if item.get("name") == "generator":
            return item.findtext(f"{_NS}value") == GENERATOR
    return False


def _when(t: float) -> str:
    return (EPOCH + timedelta(seconds=float(t))).isoformat(timespec="milliseconds").replace("+00:00", "Z")


@dataclass(frozen=True)
class _Geo:
    """ENU to the KML's coordinates about one origin."""

    home: Home
    datum: KmlDatum

    def coords(self, enu: np.ndarray) -> list[tuple[float, float, float]]:
        """``(lon, lat, alt)`` of ENU points ``(n, 3)``: degrees to 1e-9, metres to 1 mm, in the datum."""
        lat, lon, h = self.home.geodetic(np.asarray(enu, dtype=float).reshape(-1, 3))
        alt = h - self.datum.offset_m
        return [(round(float(a), 9), round(float(b), 9), round(float(c), 3)) for a, b, c in zip(lon, lat, alt,
                                                                                              strict=True)]


def _track_indices(position: np.ndarray, settings: KmlSettings) -> tuple[np.ndarray, float]:
    from optplan.setpoints.mission import decimate

    tolerance = settings.tolerance_m
    while len(index := decimate(position, tolerance)) > settings.max_points:
        tolerance *= 2.0
    return index, tolerance


def _check_photos(view: SurveyView, export: Export, k: int) -> None:
    """The photos lie on the flight's setpoints at their times (a picture shows the photos of its own flight)."""
    sp = export.setpoints
    rows = np.asarray(view.photos, dtype=float)
    if rows.ndim != 2 or rows.shape[1] != 6 or not np.all(np.isfinite(rows)):
        raise InputError("kml", f"flights[{k}].survey.photos", rows.shape, "expected finite t,x,y,z,yaw,pitch rows")
    t = rows[:, 0]
    at = np.column_stack([np.interp(t, sp.t, sp.position[:, i]) for i in range(3)])
    off = np.linalg.norm(at - rows[:, 1:4], axis=1)
    outside = (t < -1e-6) | (t > sp.duration + 1e-6)
    if outside.any() or (len(off) and off.max() > _PHOTO_OFFSET_M):
        i = int(np.argmax(outside)) if outside.any() else int(np.argmax(off))
        raise InputError("kml", f"flights[{k}].survey.photos[{i}]", rows[i, :4].tolist(), "is not on the flight's "
                         f"setpoints at its time (more than {_PHOTO_OFFSET_M:g} m off, or outside their span): not "
                         "a photo of this flight")


class _Document:
    """The KML document being built (simplekml), a folder per kind."""

    def __init__(self, name: str, geo: _Geo, several: bool):
        import simplekml

        self.simplekml = simplekml
        self.geo = geo
        self.several = several
        self.kml = simplekml.Kml(name=name)
        self.kml.document.extendeddata.newdata(name="generator", value=GENERATOR)
        self.kml.document.extendeddata.newdata(name="altitude_datum", value=geo.datum.name)
        self.tracks = self.kml.newfolder(name="Track")
        self.places = self.kml.newfolder(name="Places")
        self.photos: Any = None
        self.target: Any = None
        self.homes: list[tuple[float, float, float]] = []
        self.place_style = simplekml.Style()
        self.place_style.iconstyle.icon.href = _ICONS + "paddle/wht-blank.png"

    def _point(self, folder: Any, name: str, enu: np.ndarray | None, description: str,
               coords: tuple[float, float, float] | None = None) -> Any:
        point = folder.newpoint(name=name, coords=[coords or self.geo.coords(np.asarray(enu))[0]],
                                description=description)
        point.altitudemode = self.simplekml.AltitudeMode.absolute
        return point

    def flight(self, k: int, export: Export, settings: KmlSettings) -> None:
        """The track, the places and the photos of flight ``k``."""
        from optplan.setpoints.mission import mission_datum

        sp = export.setpoints
        label = f"flight {k + 1}: " if self.several else ""
        index, tolerance = _track_indices(sp.position, settings)
        line = self.tracks.newlinestring(name=f"{label}track".capitalize(), coords=self.geo.coords(sp.position[index]))
        line.altitudemode = self.simplekml.AltitudeMode.absolute
        line.description = (f"{len(sp)} setpoints over {sp.duration:.1f} s at {sp.rate_hz:g} Hz, drawn as {len(index)} "
                            f"of them (every setpoint within {tolerance:g} m of the line)")
        line.style.linestyle.color = _TRACK_COLOURS[k % len(_TRACK_COLOURS)]
        line.style.linestyle.width = 3
        datum = mission_datum(self.geo.home, sp.position[0], export.scene)
        lat, lon, alt = datum.planned_home
        home = (round(lon, 9), round(lat, 9), round(alt, 3))
        if home not in self.homes:
            self.homes.append(home)
            p = self._point(self.places, "Home", None, "the take-off point on the ground: mission.plan's "
                            "plannedHomePosition (arm the vehicle there)", home)
            p.style = self.place_style
        for name, i, what in (("Take-off", 0, "the first setpoint, t = 0 s"),
                              ("Goal", len(sp) - 1, f"the last setpoint, t = {sp.t[-1]:.2f} s")):
            p = self._point(self.places, f"{label}{name}".capitalize(), sp.position[i], what)
            p.timestamp.when = _when(float(sp.t[i]))
            p.style = self.place_style
        if export.survey is not None:
            _check_photos(export.survey, export, k)
            self._photos(k, export.survey)

    def _photos(self, k: int, view: SurveyView) -> None:
        from optplan.photogrammetry.georef import photo_name
        from optplan.setpoints.frames import yaw_enu_to_ned

        if self.photos is None:
            self.photos = self.kml.newfolder(name="Photos")
        folder = self.photos.newfolder(name=f"Flight {k + 1}") if self.several else self.photos
        rows = np.asarray(view.photos, dtype=float)
        coords = self.geo.coords(rows[:, 1:4])
        headings = np.degrees(yaw_enu_to_ned(rows[:, 4])) % 360.0
        datum = "above mean sea level" if self.geo.datum.msl else "in the scene's vertical datum"
        for i, (row, (lon, lat, alt), heading) in enumerate(zip(rows, coords, headings, strict=True)):
            t, pitch = float(row[0]), float(row[5])
            p = self._point(folder, photo_name(view.first_photo - 1 + i), None, f"t = {t:.2f} s on the setpoints' "
                            f"clock; camera heading {heading:.2f} degrees from north; gimbal pitch {pitch:g} degrees; "
                            f"{lat:.7f}, {lon:.7f}, {alt:.2f} m {datum}", (lon, lat, alt))
            p.timestamp.when = _when(t)
            p.style.iconstyle.heading = round(float(heading), 3)
            p.style.iconstyle.icon.href = _ICONS + "shapes/camera.png"
            p.camera = self.simplekml.Camera(longitude=lon, latitude=lat, altitude=alt,
                                             heading=round(float(heading), 3),
                                             tilt=round(min(max(90.0 + pitch, 0.0), 180.0), 3), roll=0,
                                             altitudemode=self.simplekml.AltitudeMode.absolute)

    def outline(self, ring: np.ndarray) -> None:
        """The target's outline (once)."""
        if self.target is not None:
            return
        self.target = self.kml.newfolder(name="Target")
        polygon = self.target.newpolygon(name="Target outline", outerboundaryis=self.geo.coords(ring),
                                         description="the outline of the survey's target")
        polygon.altitudemode = self.simplekml.AltitudeMode.absolute
        polygon.style.linestyle.color = "ff0000ff"
        polygon.style.linestyle.width = 2
        polygon.style.polystyle.color = "400000ff"

    def text(self) -> str:
        return str(self.kml.kml(format=True))


def write_kml(flights: Sequence[Export], path: str | Path, *, name: str | None = None, kmz: bool | None = None,
              settings: KmlSettings | None = None) -> Path:
    """Write the KML (or KMZ) of one or more flights (module docstring), completely or not at all.

    Parameters
    ----------
    flights : sequence of Export
        One per flight, in order (a split survey's flights), each with its checked setpoints, its scene (for the
        ground under the take-off point), the origin ``home`` (the same for all) and, for a survey, its photos and
        target (``survey``). ``options`` and ``actions`` are not drawn.
    path : str or Path
        The file; an existing one is replaced only when optplan wrote it (:func:`check_replaceable`).
    name : str, optional
        The document's name (default: from the first flight's scene).
    kmz : bool, optional
        A KMZ (the KML as ``doc.kml`` in a zip archive); default: when ``path`` ends in ``.kmz``.
    settings : KmlSettings, optional

    Raises
    ------
    InputError
        No flight, no ``home`` (or flights about different origins), photos that are not on their flight, or an
        existing file at ``path`` that optplan did not write.
    """
    path = Path(path)
    settings = settings or KmlSettings()
    if not flights:
        raise InputError("kml", "flights", 0, "nothing to draw: give at least one flight")
    home = flights[0].home
    if home is None:
        raise InputError("kml", "home", None, "a KML needs the geodetic position of the ENU origin: give --home "
                         "LAT,LON,ALT or an origin in the scene")
    if any(f.home != home for f in flights):
        raise InputError("kml", "home", [f.home for f in flights], "the flights are about different origins")
    kmz = path.suffix.lower() == ".kmz" if kmz is None else kmz
    check_replaceable(path)
    geo = _Geo(home, kml_datum(home))
    scene = flights[0].scene
    title = name or f"optplan {scene.name if scene is not None else 'flight'}"
    doc = _Document(title, geo, len(flights) > 1)
    for k, export in enumerate(flights):
        doc.flight(k, export, settings)
        if export.survey is not None and export.survey.outline is not None:
            doc.outline(np.asarray(export.survey.outline, dtype=float))
    doc.kml.document.description = (
        f"{title}: a picture of the flight, not a flight (fly setpoints.csv with optplan stream, or mission.plan). "
        f"{geo.datum.describe()} Times: each flight's clock from {_when(0.0)} (no real date). Google Earth's "
        "terrain is not the scene's: the clearance was judged on the scene.")
    if not geo.datum.msl:
        log.warning("%s: the scene's origin gives no geoid height: the KML's altitudes are in the scene's vertical "
                    "datum (taken as ellipsoidal), which Google Earth reads as above mean sea level (off by the "
                    "geoid's undulation if the terrain's heights are ellipsoidal)", path)
    text = doc.text()

    def write(f: IO[bytes]) -> None:
        if kmz:
            with zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("doc.kml", text)
        else:
            f.write(text.encode("utf-8"))

    return atomic_write(path, write, binary=True)


def _kml(export: Export, path: Path) -> Path:
    return write_kml([export], path, kmz=False)


def _kmz(export: Export, path: Path) -> Path:
    return write_kml([export], path, kmz=True)


FORMAT = Format(_kml, (".kml",), "Google Earth KML: the track, home, take-off, a survey's photos and target",
                view=True)
"""The ``kml`` format."""
KMZ = Format(_kmz, (".kmz",), "Google Earth KMZ (the KML zipped)", view=True)
"""The ``kmz`` format."""
