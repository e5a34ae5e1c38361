"""The rehearsal: the survey's photos rendered from the scene, reconstructed by COLMAP, and the model judged.

``rehearse_photos`` is the stage (photos in, :class:`RehearsalResult` out); ``rehearse`` runs it on a survey folder
(``optplan rehearse DIR``) and writes ``rehearsal.json``, ``rehearsal.png`` and ``rehearsal/`` (the sparse model in
COLMAP's format beside the rendered images, so that COLMAP's GUI opens it).

The steps: render each photo (:mod:`optplan.rehearsal.render`; from the cache when it holds the same pose, scene,
camera and texture), choose the pairs to match from the poses, reconstruct (:mod:`optplan.rehearsal.sfm`), align
to ENU by the camera centres and measure (:mod:`optplan.rehearsal.metrics`).
"""

from __future__ import annotations

import json
import logging
import math
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, replace
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np

import apf
from optplan.errors import InputError
from optplan.photogrammetry.camera import Camera, camera_axes
from optplan.photogrammetry.spec import RehearsalRequirement
from optplan.rehearsal import metrics
from optplan.rehearsal.render import Intrinsics, RockTexture, SceneSurface, Texture, pose_key, render, render_to
from optplan.rehearsal.result import EXHAUSTIVE_UP_TO, RehearsalResult, RehearsalSettings, RehearsalStatus, Site

__all__ = ["rehearse", "rehearse_photos", "SurveyFolder", "open_survey_folder", "write_rehearsal", "POINT_COLUMNS"]

log = logging.getLogger(__name__)


def rehearse_photos(site: Site, photos: np.ndarray, settings: RehearsalSettings, work: Path, *,
                    texture: Texture | None = None, requirement: RehearsalRequirement | None = None,
                    progress: Callable[[str], None] | None = None) -> RehearsalResult:
    """Rehearse the photos ``photos`` ``(k, 6)`` (``t,x,y,z,yaw,pitch`` as in ``photos.csv``: ENU position,
    heading in rad, gimbal pitch in degrees) of a survey of ``site`` (module docstring); ``work`` receives
    ``images/`` and the model (``sparse/``). ``texture`` default: a :class:`~optplan.rehearsal.render.RockTexture`
    of ``settings.seed`` whose finest octave is two render pixels at the depth of the GSD."""
    from optplan.folder import scene_sha256
    from optplan.rehearsal.sfm import SfmError, pairs_from_poses, reconstruct, require_pycolmap

    require_pycolmap()
    say = progress or (lambda _m: None)
    scene, target = site.scene, site.target
    positions, yaw, pitch_deg = photos[:, 1:4], photos[:, 4], photos[:, 5]
    K = Intrinsics.of(site.camera, settings.width_px)
    depth = site.camera.depth_for_gsd(site.gsd_m)
    tex = texture or RockTexture(settings.seed, 2.0 * depth / K.f)
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    surface = SceneSurface(scene)
    images = work / "images"
    if images.exists():
        shutil.rmtree(images)
    images.mkdir(parents=True)
    digest = scene_sha256(scene) or "unsaved"
    names = [f"photo_{k + 1:04d}.png" for k in range(len(positions))]

    def one(k: int) -> None:
        pose = (positions[k], float(yaw[k]), float(pitch_deg[k]))
        render_to(images / names[k], settings.cache, pose_key(digest, tex, K, *pose),
                  partial(render, surface, tex, K, *pose))

    workers = settings.threads if settings.threads > 0 else (os.cpu_count() or 1)
    with ThreadPoolExecutor(workers) as pool:          # Embree and numpy let go of the GIL: the cores share it
        for done, _ in enumerate(pool.map(one, range(len(names))), 1):
            if done % 10 == 0 or done == len(names):
                say(f"rendered {done}/{len(names)} photos")
    timings["render"] = time.perf_counter() - t0
    matching = settings.matching
    if matching == "auto":
        matching = "exhaustive" if len(names) <= EXHAUSTIVE_UP_TO else "poses"
    pairs = None if matching == "exhaustive" else pairs_from_poses(K, positions, yaw, pitch_deg, target.points,
                                                                   3.0 * depth)
    say(f"COLMAP: features, {'every pair' if pairs is None else f'{len(pairs)} pairs from the poses'}, mapping")
    t1 = time.perf_counter()
    base = RehearsalResult(RehearsalStatus.FAILED, "", settings, len(names), requirement=requirement)
    try:
        model = reconstruct(work, names, K, pairs, max_features=settings.max_features, seed=settings.seed,
                            threads=settings.threads)
    except SfmError as e:
        return replace(base, reason=str(e), timings_s={**timings, "sfm": time.perf_counter() - t1})
    timings["sfm"] = time.perf_counter() - t1
    index = {n: k for k, n in enumerate(names)}
    seen = [index[n] for n in model.names]
    truth = positions[seen]
    try:
        sim = metrics.align(model.centres, truth, model.axes, camera_axes(yaw[seen], pitch_deg[seen])[0], depth)
    except metrics.AlignmentError as e:
        return replace(base, reason=str(e), registered=len(model.names), points=len(model.points), timings_s=timings)
    sparse = work / "sparse"
    if sparse.exists():
        shutil.rmtree(sparse)
    sparse.mkdir()
    model.reconstruction.write(sparse)
    return _measure(replace(base, timings_s=timings), site, model, sim, truth, work, (K, depth))


def _measure(base: RehearsalResult, site: Site, model: Any, sim: metrics.Similarity, truth: np.ndarray,
             work: Path, optics: tuple[Intrinsics, float]) -> RehearsalResult:
    t, timings = time.perf_counter(), base.timings_s
    scene, target = site.scene, site.target
    P = sim(model.points) if len(model.points) else np.zeros((0, 3))
    counts, near = metrics.near_target(target, P)
    d_all = metrics.surface_distance(scene, P) if len(P) else np.zeros(0)
    on, signed = P[near], d_all[near]
    full = metrics.completeness(target, counts)
    residual = np.linalg.norm(sim(model.centres) - truth, axis=1)
    _write_points(work / "points.csv", P, d_all, near, model)
    timings["measure"] = time.perf_counter() - t
    a = np.abs(signed)
    distance: dict[str, float | int] = {"points_on_target": int(len(on))}
    if len(on):
        distance.update(median=float(np.median(a)), p95=float(np.percentile(a, 95)), max=float(a.max()),
                        mean_signed=float(signed.mean()))
    status, reason = RehearsalStatus.OK, f"{len(model.names)} of {base.photos} photos registered"
    K, depth = optics
    focal, far = model.camera["f"] / K.f - 1.0, float(np.median(residual)) / (depth / K.f)
    requirement = base.requirement
    if abs(focal) > metrics.MAX_FOCAL_ERROR or far > metrics.MAX_RESIDUAL_PX:
        status = RehearsalStatus.FAILED
        reason = (f"the model is not the scene: its refined focal length is {focal:+.0%} off the camera's and its "
                  f"cameras {far:.0f} rendered pixels from the planned ones (a degenerate reconstruction: a single "
                  "strip of photos, or too little overlap, leaves the geometry free); fly more lanes or another "
                  "pass")
    elif requirement is not None:
        got = full.at(requirement.density)
        if got < requirement.min_complete:
            status = RehearsalStatus.SHORT
            reason = (f"the model covers {got:.3f} of the target at {requirement.density:g} points/m^2, "
                      f"{requirement.min_complete:g} asked ({reason})")
    f = model.camera
    return replace(
        base, status=status, reason=reason, registered=len(model.names), points=len(model.points),
        pairs=model.verified_pairs, reprojection_px=float(model.point_errors_px.mean()) if len(P) else math.nan,
        track_length=float(model.track_lengths.mean()) if len(P) else math.nan,
        camera=f, alignment={"scale": sim.scale, "rotation": sim.R.tolist(), "translation_m": sim.t.tolist()},
        camera_residual_m={"median": float(np.median(residual)), "max": float(residual.max())},
        distance_m=distance, completeness=full.fractions,
        holes=[h.summary(scene) for h in metrics.holes(target, full.density)],
        doming=metrics.doming(target, on, signed), timings_s=timings, density=full.density, on_target=on,
        signed_m=signed, model=model)


POINT_COLUMNS = ("x", "y", "z", "distance_m", "on_target", "error_px", "track_length")
"""The columns of ``rehearsal/points.csv``: every model point in ENU (m), its exact signed distance to the scene's
surface (m, positive in front), whether it lies within ``RADIUS_M`` of the target, its reprojection error (px) and
the photos that see it."""


def _write_points(path: Path, P: np.ndarray, distance: np.ndarray, near: np.ndarray, model: Any) -> None:
    rows = np.column_stack([P, distance, near.astype(float), model.point_errors_px, model.track_lengths])
    np.savetxt(path, rows, delimiter=",", header=",".join(POINT_COLUMNS), comments="",
               fmt=["%.17g"] * 4 + ["%d", "%.6g", "%d"])


@dataclass(frozen=True)
class SurveyFolder:
    """What a rehearsal reads of a survey folder: its scene (checked to be the survey's), request and photos."""

    path: Path
    summary: dict[str, Any]
    site: Site
    photos: np.ndarray
    """``(k, 6)`` ``t,x,y,z,yaw,pitch`` of every photo (those kept by a resume first)."""
    requirement: RehearsalRequirement | None
    """The scene's ``survey.rehearsal``."""


def open_survey_folder(folder: str | Path) -> SurveyFolder:
    """A successful survey's folder (one flight, a flight of several, or the folder of them all).

    Raises
    ------
    InputError
        Not a survey folder, not a successful one, or one whose scene changed since.
    """
    from optplan.folder import read_summary
    from optplan.photogrammetry.photos import read_photo_rows
    from optplan.photogrammetry.spec import survey_spec
    from optplan.photogrammetry.target import build_target

    path = Path(folder)
    file = path / "summary.json"
    summary = read_summary(path, "`optplan survey`")
    s = summary.get("survey")
    if not isinstance(s, dict):
        raise InputError(str(file), "survey", None, "not a survey's folder: run `optplan survey SCENE --out DIR`")
    if summary.get("success") is not True:
        raise InputError(str(file), "success", summary.get("success"), f"the survey did not succeed "
                         f"({s.get('reason', 'no reason recorded')}): there are no photos to rehearse")
    scene = _scene(path, summary)
    try:
        camera = Camera(**s["camera_profile"])
    except (KeyError, TypeError, InputError) as e:
        raise InputError(str(file), "survey.camera_profile", s.get("camera_profile"), f"does not read ({e}): "
                         "re-run `optplan survey`") from None
    spec = survey_spec(scene.survey, scene.source, gsd_cm=s["gsd_cm"], pitches_deg=s["pitches_deg"], camera=camera)
    target = build_target(spec.target, scene, scene.source, coverage=spec.coverage)
    rows = read_photo_rows(path / "photos.csv")
    if (path / "kept.csv").is_file():
        rows = np.vstack([read_photo_rows(path / "kept.csv"), rows])
    return SurveyFolder(path, summary, Site(scene, target, camera, spec.gsd_m), rows, spec.rehearsal)


def _scene(path: Path, summary: dict[str, Any]) -> apf.Scene:
    """The scene of a survey folder, checked to be the one it was planned in; that of its first flight for the
    folder of a survey in several (the flights' scene, bound to the folder by its digest)."""
    from optplan.folder import FLIGHT_FOLDERS, PlanFolder

    file = path / "summary.json"
    ref = summary.get("reference")
    if not isinstance(ref, dict):
        raise InputError(str(file), "reference", None, "missing: re-run `optplan survey`")
    if summary["survey"].get("flights"):
        first = path / FLIGHT_FOLDERS[0] / "summary.json"
        try:
            flight = json.loads(first.read_text())
        except (OSError, ValueError) as e:
            raise InputError(str(first), "<file>", None, f"the survey's first flight does not read ({e}): re-run "
                             "`optplan survey`") from None
        if not isinstance(flight, dict) or flight.get("reference", {}).get("scene_sha256") != ref.get("scene_sha256"):
            raise InputError(str(first), "reference.scene_sha256", None, "not the scene of the survey's folder: "
                             "re-run `optplan survey`")
        return PlanFolder(first.parent, flight).scene()
    for key in ("scene_file", "start", "goal", "clearance_m"):
        if key not in summary:
            raise InputError(str(file), key, None, "missing: re-run `optplan survey`")
    return PlanFolder(path, summary).scene()


def rehearse(folder: str | Path | SurveyFolder, settings: RehearsalSettings | None = None, *,
             texture: Texture | None = None, requirement: RehearsalRequirement | None = None,
             progress: Callable[[str], None] | None = None) -> RehearsalResult:
    """Rehearse a survey folder's photos (module docstring) and add ``rehearsal.json``, ``rehearsal.png`` and
    ``rehearsal/`` to it (replacing an earlier rehearsal's; ``summary.json`` lists them in its ``outputs``, so that
    the next survey written there replaces them too). ``requirement`` default: the scene's ``survey.rehearsal``.

    Raises
    ------
    InputError
        Not a successful survey folder (:func:`open_survey_folder`), or one another optplan run is writing.
    optplan.rehearsal.sfm.SfmError
        pycolmap or embreex missing.
    """
    from optplan.folder import folder_lock

    sf = folder if isinstance(folder, SurveyFolder) else open_survey_folder(folder)
    settings = settings or RehearsalSettings()
    with folder_lock(sf.path):
        work = Path(tempfile.mkdtemp(prefix=".optplan-staging-rehearsal-", dir=sf.path))
        try:
            result = rehearse_photos(sf.site, sf.photos, settings, work, texture=texture,
                                     requirement=requirement or sf.requirement, progress=progress)
            write_rehearsal(sf.path, result, sf.site, work)
            _list_outputs(sf.path, result)
        finally:
            shutil.rmtree(work, ignore_errors=True)
    return result


def write_rehearsal(folder: Path, result: RehearsalResult, site: Site, work: Path) -> list[str]:
    """``rehearsal.json``, ``rehearsal.png`` and ``rehearsal/`` (``work``'s images and sparse model, moved) in
    ``folder``; their names."""
    from optplan._io import atomic_write
    from optplan.rehearsal.plot import plot_rehearsal

    atomic_write(folder / "rehearsal.json", lambda f: f.write(json.dumps(result.summary(), indent=2) + "\n"))
    plot_rehearsal(result, site.target, site.scene, folder / "rehearsal.png")
    keep = folder / "rehearsal"
    if keep.exists():
        shutil.rmtree(keep)
    keep.mkdir()
    for name in ("images", "sparse", "points.csv"):
        if (work / name).exists():
            shutil.move(work / name, keep / name)          # the work folder may be on another file system
    return ["rehearsal.json", "rehearsal.png", "rehearsal"]


def _list_outputs(folder: Path, result: RehearsalResult) -> None:
    """Add the rehearsal's files to ``summary.json``'s ``outputs`` and its outcome to ``survey.rehearsal``."""
    from optplan.folder import REHEARSAL_FILES, add_outputs

    add_outputs(folder, REHEARSAL_FILES, lambda summary: summary["survey"].__setitem__("rehearsal", result.brief()))
