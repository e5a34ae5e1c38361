"""What a rehearsal is asked for and what it ends with: its settings, status and result (``rehearsal.json``)."""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, field
from enum import StrEnum
from pathlib import Path
from typing import Any

import numpy as np

import apf
from optplan.errors import InputError
from optplan.photogrammetry.camera import Camera
from optplan.photogrammetry.spec import RehearsalRequirement
from optplan.photogrammetry.target import Target
from optplan.rehearsal import metrics

__all__ = ["RehearsalSettings", "RehearsalStatus", "RehearsalResult", "Site", "MATCHING", "EXHAUSTIVE_UP_TO",
           "default_cache"]

MATCHING = ("auto", "poses", "exhaustive")
"""How the image pairs to match are chosen: ``poses`` from the planned poses (:func:`~optplan.rehearsal.sfm.
pairs_from_poses`), ``exhaustive`` every pair, ``auto`` every pair up to :data:`EXHAUSTIVE_UP_TO` photos, else by
the poses."""
EXHAUSTIVE_UP_TO = 20
"""Most photos ``auto`` matches exhaustively."""


def default_cache() -> Path:
    """The render cache: ``$XDG_CACHE_HOME/optplan/renders`` (``~/.cache/optplan/renders``)."""
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return Path(base) / "optplan" / "renders"


@dataclass(frozen=True)
class RehearsalSettings:
    """How a rehearsal renders and reconstructs.

    Raises
    ------
    InputError
        On a value out of range.
    """

    width_px: int = 960
    """Width of the rendered photos, px (their height keeps the camera's aspect)."""
    max_features: int = 8192
    """Most SIFT features an image."""
    matching: str = "auto"
    """:data:`MATCHING`."""
    seed: int = 0
    """Seed of the procedural texture and of COLMAP's random choices."""
    cache: Path | None = field(default_factory=default_cache)
    """Folder of cached renders (``None``: no cache)."""
    threads: int = -1
    """Threads of the renders and of COLMAP (-1: every core)."""

    def __post_init__(self) -> None:
        src = "rehearsal"
        for key, lo, hi in (("width_px", 160, 8000), ("max_features", 256, 65536)):
            v = getattr(self, key)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(src, key, v, f"expected a whole number in {lo}..{hi}")
        if self.matching not in MATCHING:
            raise InputError(src, "matching", self.matching, f"expected one of {', '.join(MATCHING)}")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or self.seed < 0:
            raise InputError(src, "seed", self.seed, "expected a whole number >= 0")
        if isinstance(self.threads, bool) or not isinstance(self.threads, int) or self.threads == 0:
            raise InputError(src, "threads", self.threads, "expected -1 (every core) or a number of threads >= 1")

    @classmethod
    def quick(cls, **kw: Any) -> RehearsalSettings:
        """Half the resolution and features: an answer in seconds, a lower bound on the model's density."""
        return cls(**{"width_px": 480, "max_features": 2048, **kw})

    def summary(self) -> dict[str, Any]:
        return {"width_px": self.width_px, "max_features": self.max_features, "matching": self.matching,
                "seed": self.seed, "cache": self.cache is not None}


class RehearsalStatus(StrEnum):
    OK = "ok"
    SHORT = "short: the model covers less of the target than the survey asks"
    FAILED = "failed: COLMAP made no model of the photos that is the scene"


@dataclass(frozen=True)
class RehearsalResult:
    """A rehearsal's outcome (``rehearsal.json``)."""

    status: RehearsalStatus
    reason: str
    settings: RehearsalSettings
    photos: int
    registered: int = 0
    points: int = 0
    pairs: int = 0
    reprojection_px: float = math.nan
    track_length: float = math.nan
    camera: dict[str, float] = field(default_factory=dict)
    alignment: dict[str, Any] = field(default_factory=dict)
    """The similarity from the model's frame to ENU (``x_enu = scale * rotation @ x + translation_m``)."""
    camera_residual_m: dict[str, float] = field(default_factory=dict)
    distance_m: dict[str, float | int] = field(default_factory=dict)
    completeness: dict[float, float] = field(default_factory=dict)
    holes: list[dict[str, Any]] = field(default_factory=list)
    doming: metrics.Doming | None = None
    requirement: RehearsalRequirement | None = None
    timings_s: dict[str, float] = field(default_factory=dict)
    density: np.ndarray | None = field(default=None, repr=False)
    """``(N,)`` points/m^2 about each target sample (for the picture)."""
    on_target: np.ndarray | None = field(default=None, repr=False)
    """``(m, 3)`` the aligned points near the target, ENU."""
    signed_m: np.ndarray | None = field(default=None, repr=False)
    """``(m,)`` their signed distances to the surface."""
    model: Any = field(default=None, repr=False)

    @property
    def ok(self) -> bool:
        return self.status is RehearsalStatus.OK

    def brief(self) -> dict[str, Any]:
        """The outcome in a few keys (the survey's ``summary.json``, ``survey.rehearsal``)."""
        full = self.summary()
        return {k: full[k] for k in ("status", "reason", "photos", "registered", "points", "completeness",
                                     "distance_to_surface_m")} | {"file": "rehearsal.json"}

    def summary(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "status": self.status.value, "reason": self.reason, "settings": self.settings.summary(),
            "photos": self.photos, "registered": self.registered, "points": self.points, "pairs_matched": self.pairs,
            "reprojection_error_px": self.reprojection_px, "mean_track_length": self.track_length,
            "camera": self.camera, "alignment": self.alignment, "camera_residual_m": self.camera_residual_m,
            "distance_to_surface_m": self.distance_m,
            "completeness": {f"{d:g}_per_m2": v for d, v in self.completeness.items()},
            "completeness_radius_m": metrics.RADIUS_M, "holes": self.holes,
            "doming": None if self.doming is None else {"spread_m": self.doming.spread_m, "bend_m": self.doming.bend_m,
                                                        "rms_m": self.doming.rms_m, "bias_m": self.doming.bias_m},
            "timings_s": {k: round(v, 3) for k, v in self.timings_s.items()},
            "note": "rendered photos are an upper bound on what real photos give (no distortion, blur, noise, "
                    "exposure change, vegetation or water)"}
        if self.requirement is not None:
            r = self.requirement
            out["required"] = {"min_complete": r.min_complete, "density_per_m2": r.density}
        return dict(_json_safe(out))


@dataclass(frozen=True)
class Site:
    """Where and how the photos are taken: the scene, the survey's target, its camera and GSD (m/px)."""

    scene: apf.Scene
    target: Target
    camera: Camera
    gsd_m: float


def _json_safe(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _json_safe(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_json_safe(v) for v in x]
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# -- the survey folder --------------------------------------------------------------------------------------------
