"""Structure from motion on the rendered photos: COLMAP through pycolmap, on the CPU.

Problem
-------
Reconstruct the rendered photos as a user's SfM software would reconstruct the real ones: features, matching,
incremental mapping with the intrinsics refined (focal length and radial distortion, as for a real camera whose
calibration is not known to the pixel: this is what lets parallel views bend the model, "doming").

Method
------
SIFT features (COLMAP's, at most ``max_features`` an image, first octave 0: the renders have no detail below the
pixel to find by upsampling); one shared ``SIMPLE_RADIAL`` camera whose focal length starts from the survey camera's
(as EXIF gives it); the image pairs to match chosen from the known poses (:func:`pairs_from_poses`: photos whose
views of the target overlap), or every pair (``exhaustive``: the 12-minute way for 70 photos); geometric
verification and incremental mapping with COLMAP's defaults and a fixed random seed. The largest model is kept.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from optplan.errors import OptplanError
from optplan.photogrammetry.camera import camera_axes
from optplan.rehearsal.render import Intrinsics

__all__ = ["SfmError", "require_pycolmap", "pairs_from_poses", "reconstruct", "Model", "MIN_PAIR_OVERLAP",
           "MAX_PAIRS_PER_PHOTO"]

MIN_PAIR_OVERLAP = 0.1
"""Least share of the target points in the smaller of two frames that both frames hold, for the pair to be matched."""
MAX_PAIRS_PER_PHOTO = 16
"""Most pairs a photo is matched in (those of the largest overlap)."""
log = logging.getLogger(__name__)


class SfmError(OptplanError):
    """Structure from motion could not run (pycolmap missing) or reconstructed nothing."""


def require_pycolmap() -> Any:
    """pycolmap, or a clear error saying how to install it."""
    try:
        import pycolmap
    except ImportError as e:
        raise SfmError(f"the rehearsal needs pycolmap and embreex ({e}): pip install -e \".[rehearsal]\"") from None
    return pycolmap


@dataclass(frozen=True)
class Model:
    """A sparse reconstruction, in its own frame (COLMAP's arbitrary similarity of the world)."""

    names: tuple[str, ...]
    """The registered images' names."""
    centres: np.ndarray
    """``(k, 3)`` their camera centres."""
    axes: np.ndarray
    """``(k, 3)`` their optical axes (unit)."""
    points: np.ndarray
    """``(m, 3)`` the 3-D points."""
    point_errors_px: np.ndarray
    """``(m,)`` each point's mean reprojection error, px."""
    track_lengths: np.ndarray
    """``(m,)`` images seeing each point."""
    camera: dict[str, float]
    """The refined intrinsics: ``f`` (px), ``cx``, ``cy``, ``k1``."""
    pairs: int
    """Image pairs matched."""
    verified_pairs: int
    """Pairs with a verified two-view geometry."""
    reconstruction: Any
    """The pycolmap Reconstruction (written as the sparse model)."""


def pairs_from_poses(K: Intrinsics, positions: np.ndarray, yaw: np.ndarray, pitch_deg: np.ndarray,
                     points: np.ndarray, max_depth_m: float) -> list[tuple[int, int]]:
    """The photo pairs worth matching: both frames hold at least :data:`MIN_PAIR_OVERLAP` of the target points
    ``points`` in the smaller one (in frame, in front, nearer than ``max_depth_m``; occlusion not tested), at most
    :data:`MAX_PAIRS_PER_PHOTO` a photo (the largest overlaps)."""
    axis, right, up = camera_axes(yaw, pitch_deg)
    th, tv = K.width / (2 * K.f), K.height / (2 * K.f)
    seen = []
    for k in range(len(positions)):
        v = points - positions[k]
        z = v @ axis[k]
        seen.append((z > 0) & (z < max_depth_m) & (np.abs(v @ right[k]) <= z * th) & (np.abs(v @ up[k]) <= z * tv))
    S = np.array(seen, dtype=np.float32)
    common = S @ S.T
    size = S.sum(axis=1)
    share = common / np.maximum(np.minimum.outer(size, size), 1.0)
    np.fill_diagonal(share, 0.0)
    keep = np.zeros_like(share, dtype=bool)
    for i in range(len(share)):
        best = np.argsort(-share[i])[:MAX_PAIRS_PER_PHOTO]
        keep[i, best[share[i, best] >= MIN_PAIR_OVERLAP]] = True
    keep |= keep.T
    first, second = np.nonzero(np.triu(keep, 1))
    return list(zip(first.tolist(), second.tolist(), strict=True))


def reconstruct(work: Path, names: Sequence[str], K: Intrinsics, pairs: list[tuple[int, int]] | None, *,
                max_features: int, seed: int, threads: int = -1) -> Model:
    """Reconstruct the images ``names`` of ``work / "images"`` (see the module docstring); ``pairs`` ``None``
    matches every pair. The database and the models are written under ``work``.

    Raises
    ------
    SfmError
        pycolmap missing, or no model of at least two images.
    """
    pycolmap = require_pycolmap()
    pycolmap.logging.minloglevel = 0 if log.isEnabledFor(logging.DEBUG) else 2     # COLMAP's own log: errors only
    images = work / "images"
    db = work / "database.db"
    db.unlink(missing_ok=True)
    reader = pycolmap.ImageReaderOptions(camera_model="SIMPLE_RADIAL",
                                         camera_params=f"{K.f},{K.centre[0]},{K.centre[1]},0")
    extraction = pycolmap.FeatureExtractionOptions(num_threads=threads)
    extraction.sift.max_num_features = max_features
    extraction.sift.first_octave = 0
    pycolmap.extract_features(db, images, image_names=list(names), camera_mode=pycolmap.CameraMode.SINGLE,
                              reader_options=reader, extraction_options=extraction,
                              device=pycolmap.Device.cpu)
    matching = pycolmap.FeatureMatchingOptions(num_threads=threads)
    verification = pycolmap.TwoViewGeometryOptions()
    verification.ransac.random_seed = seed
    if pairs is None:
        pycolmap.match_exhaustive(db, matching_options=matching, verification_options=verification,
                                  device=pycolmap.Device.cpu)
        count = len(names) * (len(names) - 1) // 2
    else:
        listing = work / "pairs.txt"
        listing.write_text("".join(f"{names[i]} {names[j]}\n" for i, j in pairs))
        pycolmap.match_image_pairs(db, matching_options=matching, verification_options=verification,
                                   pairing_options=pycolmap.ImportedPairingOptions(match_list_path=str(listing)),
                                   device=pycolmap.Device.cpu)
        count = len(pairs)
    verified = _verified_pairs(pycolmap, db)
    options = pycolmap.IncrementalPipelineOptions(num_threads=threads, random_seed=seed)
    options.mapper.random_seed = seed
    options.triangulation.random_seed = seed
    out = work / "models"
    models = pycolmap.incremental_mapping(db, images, out, options)
    if not models:
        raise SfmError(f"COLMAP reconstructed nothing from {len(names)} photos ({verified} of {count} pairs "
                       "verified): the photos do not overlap enough to start a model")
    rec = max(models.values(), key=lambda r: (r.num_reg_images(), r.num_points3D()))
    return _model(rec, count, verified)


def _verified_pairs(pycolmap: Any, db: Path) -> int:
    database = pycolmap.Database.open(db)
    try:
        return int(database.num_verified_image_pairs())
    finally:
        database.close()


def _model(rec: Any, pairs: int, verified: int) -> Model:
    ids = sorted(rec.reg_image_ids())
    names = tuple(rec.image(i).name for i in ids)
    centres = np.array([rec.image(i).projection_center() for i in ids], dtype=float).reshape(-1, 3)
    axes = np.array([rec.image(i).viewing_direction() for i in ids], dtype=float).reshape(-1, 3)
    pts = rec.points3D
    keys = sorted(pts)
    P = np.array([pts[k].xyz for k in keys], dtype=float).reshape(-1, 3)
    err = np.array([pts[k].error for k in keys], dtype=float)
    track = np.array([pts[k].track.length() for k in keys], dtype=int)
    cam = next(iter(rec.cameras.values()))
    f, cx, cy, k1 = (float(v) for v in cam.params[:4])
    return Model(names, centres, axes, P, err, track, {"f": f, "cx": cx, "cy": cy, "k1": k1}, pairs, verified, rec)
