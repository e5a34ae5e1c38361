"""Places of a survey for its messages and its summary: ENU metres and, with the scene's origin, WGS84 latitude and
longitude (a refusal says where it happened in both)."""

from __future__ import annotations

from typing import Any

import numpy as np

from apf import Scene

__all__ = ["place", "where"]


def place(scene: Scene, p: np.ndarray) -> dict[str, Any]:
    """A point of the scene as ENU metres and, with the scene's origin, WGS84 latitude, longitude (degrees) and
    ellipsoidal height (m)."""
    p = np.asarray(p, dtype=float)
    out: dict[str, Any] = {"enu_m": [round(float(v), 2) for v in p]}
    if scene.origin is not None:
        import pymap3d

        o = scene.origin
        lat, lon, h = pymap3d.enu2geodetic(p[0], p[1], p[2], o.lat, o.lon, o.alt)
        out.update(lat=round(float(lat), 7), lon=round(float(lon), 7), height_m=round(float(h), 2))
    return out


def where(scene: Scene, p: np.ndarray) -> str:
    """``[x, y, z] m ENU (lat .., lon ..)`` for a message."""
    at = place(scene, p)
    geo = f" (lat {at['lat']:.6f}, lon {at['lon']:.6f})" if "lat" in at else ""
    return f"{np.round(p, 1).tolist()} m ENU{geo}"
