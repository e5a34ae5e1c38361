"""Benchmark: does a survey's photo set make a model? The rehearsal (``optplan rehearse``) on full plans, their
weaker variants and without convergent views, and its speed beside exhaustive matching.

Problem measured: a photo set is rendered from the scene's surface and reconstructed by COLMAP (pycolmap, CPU); the
model is aligned to ENU by the planned cameras and judged against the exact surface (``docs/rehearsal.md``). The
photo sets, per scene:

- ``full``: the plan as ``optplan survey`` makes it (convergent views on, the default);
- ``facing``: the same survey with ``convergence_deg: 0`` (every photo faces the face: parallel views);
- ``every 3rd``: every third photo of ``full``;
- ``first pass``: the photos of ``full``'s first pass only (its first gimbal pitch);
- ``single -30``: a survey of one pass pitched -30 degrees (its coverage asked lowered to 0.5, so that it is planned
  where one pass covers less than 0.95 by optplan's rule).

Scenes: the shipped ``sea-cliff-survey`` (a 60 m DEM face), and two of ``comparisons/survey_faces.py`` that the
rehearsal was not built on: a rough-toed cliff (seed 3) and a bay (a curved cliff), each surveyed in passes at 0 and
-25 degrees. Speed, after those: the sea cliff's full plan rehearsed with an empty render cache, again with the
cache, with ``--quick`` (empty cache), and with exhaustive matching (every pair, as the issue's first run did).
Run: ``python -m comparisons.bench_rehearsal [--fast]`` (writes ``results/rehearsal.csv`` and ``.md``; ``--fast``
skips the exhaustive run).
"""

from __future__ import annotations

import argparse
import json
import math
import tempfile
import time
from pathlib import Path
from typing import Any

import yaml

from comparisons._report import write_table

ROOT = Path(__file__).resolve().parent.parent
CLIFF = ROOT / "scenes" / "sea-cliff-survey.yaml"


def _scenes(folder: Path) -> dict[str, Path]:
    from comparisons.survey_faces import SHAPES, rough_toe, survey_scene

    out = {"sea-cliff-survey": CLIFF}
    folder.mkdir(parents=True, exist_ok=True)
    for name, heights in (("rough-toe-3", rough_toe(3)), ("bay", SHAPES["bay"])):
        path = survey_scene(folder, name, heights, z=(3.0, 20.0))
        data = yaml.safe_load(path.read_text())
        data["survey"]["pitches_deg"] = [0, -25]
        path.write_text(yaml.safe_dump(data))
        out[name] = path
    return out


def _survey(scene: Path, out: Path, **change: Any) -> Path:
    """The survey of ``scene`` with ``change`` to its section, written to ``out``."""
    from optplan.cli import main

    data = yaml.safe_load(scene.read_text())
    data["survey"].update(change)
    variant = out.parent / f"{out.name}.yaml"
    for o in data.get("obstacles", []):         # a DEM's path is the scene file's: keep it found
        if "file" in o and not Path(o["file"]).is_absolute():
            o["file"] = str((scene.parent / o["file"]).resolve())
    variant.write_text(yaml.safe_dump(data))
    if main(["survey", str(variant), "--out", str(out), "--no-plot"]) != 0:
        raise SystemExit(f"the survey of {scene} with {change} failed")
    return out


def _cm(v: Any) -> Any:
    return round(100 * v, 2) if isinstance(v, float) and math.isfinite(v) else ""


def _row(scene: str, photos: str, result: Any, seconds: float, focal_px: float) -> dict[str, Any]:
    s = result.summary()
    d, c, dm = s["distance_to_surface_m"], s["completeness"], s["doming"] or {}
    return {"scene": scene, "photos": photos, "status": result.status.value.split(":")[0],
            "registered": f"{result.registered}/{result.photos}", "points": result.points,
            "on_target": d.get("points_on_target", 0), "complete_1": round(c["1_per_m2"], 3),
            "complete_3": round(c["3_per_m2"], 3), "complete_10": round(c["10_per_m2"], 3),
            "median_cm": _cm(d.get("median")), "p95_cm": _cm(d.get("p95")), "bend_cm": _cm(dm.get("bend_m")),
            "bias_cm": _cm(dm.get("bias_m")),
            "focal_error": f"{s['camera']['f'] / focal_px - 1:+.2%}" if s["camera"] else "",
            "holes_m2": round(sum(h["area_m2"] for h in s["holes"]), 1), "seconds": round(seconds, 1)}


def _rehearse(folder: Path, rows: Any, settings: Any, work: Path) -> tuple[Any, float]:
    from optplan.rehearsal import rehearse_photos
    from optplan.rehearsal.run import open_survey_folder

    sf = open_survey_folder(folder)
    t0 = time.perf_counter()
    result = rehearse_photos(sf.site, sf.photos if rows is None else rows, settings, work)
    return result, time.perf_counter() - t0


def main(argv: list[str] | None = None) -> int:
    from optplan.rehearsal import RehearsalSettings
    from optplan.rehearsal.render import Intrinsics
    from optplan.rehearsal.run import open_survey_folder

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--fast", action="store_true", help="leave out the exhaustive-matching run")
    args = ap.parse_args(argv)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp)
        cache = base / "cache"
        settings = RehearsalSettings(cache=cache)
        for name, scene in _scenes(base / "scenes").items():
            full = _survey(scene, base / f"{name}-full")
            sf = open_survey_folder(full)
            focal = Intrinsics.of(sf.site.camera, settings.width_px).f
            first = sf.photos[:, 5] == sf.photos[0, 5]
            sets: list[tuple[str, Path, Any]] = [
                ("full", full, None), ("facing", _survey(scene, base / f"{name}-facing", convergence_deg=0), None),
                ("every 3rd", full, sf.photos[::3]), ("first pass", full, sf.photos[first]),
                ("single -30", _survey(scene, base / f"{name}-low", pitches_deg=[-30], coverage=0.5), None)]
            for label, folder, photos in sets:
                result, seconds = _rehearse(folder, photos, settings, base / f"work-{name}-{label}")
                rows.append(_row(name, label, result, seconds, focal))
                print(json.dumps(rows[-1]), flush=True)
        full = base / "sea-cliff-survey-full"
        speed = [("full, empty cache", RehearsalSettings(cache=base / "cold")), ("full, renders cached", settings),
                 ("full --quick", RehearsalSettings.quick(cache=base / "q"))]
        if not args.fast:
            speed.append(("full, exhaustive matching", RehearsalSettings(cache=cache, matching="exhaustive")))
        for label, s in speed:
            result, seconds = _rehearse(full, None, s, base / f"work-speed-{label}")
            focal = Intrinsics.of(open_survey_folder(full).site.camera, s.width_px).f
            rows.append(_row("sea-cliff-survey", label, result, seconds, focal))
            print(json.dumps(rows[-1]), flush=True)
    notes = ("On this machine (2 shared cores). Each photo set rendered at 960 px wide (the camera's aspect) with the "
             "seeded rock texture, reconstructed by COLMAP 4 through pycolmap (SIFT, at most 8,192 features, pairs "
             "from the planned poses unless said, incremental mapping with the focal length and k1 refined), aligned "
             "by the planned cameras. registered: photos in the model; on_target: its points within 1 m of the "
             "target; complete_N: the target's area with at least N model points per m^2 (within 1 m); median_cm, "
             "p95_cm: |distance| of those points to the exact surface; bend_cm: the spread over the face of the "
             "quadratic terms of their signed distances (doming), bias_cm: their mean offset; focal_error: the "
             "refined focal length against the camera's; holes_m2: the area of the five largest holes (below "
             "3 points/m^2). status failed: the model is not the scene (its focal length or cameras off: a "
             "degenerate reconstruction). seconds: the rehearsal (render, COLMAP, measures), one run; the speed rows "
             "last: 'empty cache' renders every photo, 'renders cached' takes them from the cache. Rendered photos "
             "are an upper bound on what real photos give.")
    print(write_table("rehearsal", rows, "optplan rehearse: photo sets rendered and reconstructed by COLMAP", notes,
                      packages=("pycolmap", "embreex", "numpy", "trimesh")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

