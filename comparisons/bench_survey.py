"""Benchmark: ``optplan survey`` on the shipped survey scenes, against a flat-plane facade survey (issue 15).

Problem measured: from a scene with a ``survey`` section to flight-ready setpoints with the photos timed on them,
the coverage computed (``docs/survey.md``): ``scenes/sea-cliff-survey.yaml`` (60 m of a 45 m sea cliff with a
gully, 1 m DEM, 1 cm/px, 75/65 % overlap, pitches 0 and -30 degrees) and ``scenes/wall-survey.yaml`` (a 20 m x 10 m
box face at 0.5 cm/px from a take-off on the ground).

- ``optplan``: :func:`optplan.survey` with the defaults, the median of :data:`REPEATS` runs in this process (the
  imports and the DEM read before, not timed), with its stage times;
- ``flat facade``: what the facade modes of survey planners fly (a plane parallel to the face at a constant
  standoff): the same stations, standoff, heading and pitches as optplan's lanes, on the face's mean plane moved
  out by the standoff instead of following the surface; the photos taken there exactly (no trajectory, no blur),
  their coverage computed by the same rule, and the least exact distance of its lanes to the scene.

The sea cliff also runs at 0.5 cm/px (:data:`CASES`); then the faces of ``comparisons/survey_faces.py`` (seeded rough
toes with the target's lowest band 3 m up, a benched quarry face, a bay, a buttress in front of the face; each from
a take-off on its beach), written to a temporary folder. Each optplan row also gives the mission's replay as PX4
flies it (the photos it takes, their coverage and their largest distance to ``photos.csv``) and the ground control
markers suggested. Run: ``python -m comparisons.bench_survey`` (writes ``results/survey.csv`` and ``.md``).
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

import numpy as np

from comparisons._report import write_table
from comparisons.survey_faces import write_faces

ROOT = Path(__file__).resolve().parent.parent
CASES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("sea-cliff-survey", {}), ("sea-cliff-survey", {"gsd_cm": 0.5, "max_flight_min": 120}), ("wall-survey", {}))
"""The scenes and what changes from their survey section (at 0.5 cm/px the standoff halves and the cliff's relief
weighs twice as much against it; that flight is longer than the scene's battery, which is lifted here to compare
the coverage)."""
OPTIONS = {"gsd_cm": "--gsd", "max_flight_min": "--max-flight-min"}
REPEATS = 3


def _optplan(scene, overrides: dict) -> tuple[dict, Any]:
    from optplan import survey

    runs = []
    for _ in range(REPEATS):
        t0 = time.perf_counter()
        result = survey(scene, **overrides)
        runs.append((time.perf_counter() - t0, result))
    plan_s, result = sorted(runs, key=lambda r: r[0])[len(runs) // 2]
    s = result.survey_summary()
    traj = result.plan.summary()["trajectory"] if result.plan is not None else {}
    t = result.timings_s
    row: dict[str, Any] = {"method": "optplan", "status": result.status.value, "plan_s": round(plan_s, 2),
                           "plan_s_runs": " ".join(f"{r[0]:.2f}" for r in runs)}
    row.update({f"{k}_s": round(t.get(k, float("nan")), 2)
                for k in ("lanes", "transits", "minsnap", "coverage", "gcp", "mission")})
    row.update(lanes=s.get("lanes", {}).get("count"), photos=s.get("photos"), coverage=_r(s.get("coverage"), 4),
               worst_gsd_cm=_r(s.get("worst_gsd_cm"), 3), max_blur_px=_r(s.get("max_blur_px"), 3),
               min_interval_s=_r(s.get("min_photo_interval_s"), 2), flight_min=_r(s.get("flight_time_s", 0) / 60, 1),
               min_clearance_m=_r(traj.get("min_clearance_m"), 3))
    replay = s.get("mission", {}).get("replay", {}) if isinstance(s.get("mission"), dict) else {}
    row.update(replay_photos=replay.get("photos"), replay_coverage=_r(replay.get("coverage"), 4),
               replay_offset_m=_r(replay.get("max_photo_offset_m"), 2), gcps=len(s.get("gcp", [])))
    return row, result


def _flat(scene, result) -> dict:
    """The flat facade: optplan's grid of stations on the mean plane moved out by the standoff."""
    from optplan.photogrammetry import compute_coverage
    from optplan.photogrammetry.lanes import lane_grid

    spec, target = result.spec, result.target
    grid = lane_grid(target, spec, scene)
    cams, pitch, lanes = [], [], []
    for k, (p, axis, heights) in enumerate(grid.passes):
        for t in heights:
            path = grid.aims(target, t) - grid.for_pass(k).standoff_m * axis
            lanes.append(path)
            cams.append(path[np.isin(grid.s, grid.stations)])
            pitch += [p] * len(grid.stations)
    C = np.concatenate(cams)
    t0 = time.perf_counter()
    cov = compute_coverage(target, (C, np.full(len(C), grid.yaw_rad), np.array(pitch)), spec.camera, spec.gsd_m, scene,
                           spec.min_views)
    cov_s = time.perf_counter() - t0
    clearance = min(float(scene.geometry.path_clearance(p)) for p in lanes)
    return {"method": "flat facade", "status": "ok" if clearance >= scene.clearance else "breaks the clearance",
            "plan_s": "", "coverage_s": round(cov_s, 2), "lanes": len(lanes), "photos": len(C),
            "coverage": round(cov.fraction, 4), "worst_gsd_cm": _r(100 * cov.worst_gsd_m, 3),
            "min_clearance_m": round(clearance, 3)}


def _r(v, n):
    return None if v is None or not np.isfinite(v) else round(float(v), n)


def main(argv: list[str] | None = None) -> int:
    import apf

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.parse_args(argv)
    rows = []
    faces = tempfile.TemporaryDirectory()
    cases = [(name, ROOT / "scenes" / f"{name}.yaml", overrides) for name, overrides in CASES]
    cases += [(p.stem, p, {}) for p in write_faces(Path(faces.name))]
    for name, path, overrides in cases:
        scene = apf.load_scene(path)
        ours, result = _optplan(scene, overrides)
        extra = [f"{OPTIONS[k]}={v}" for k, v in overrides.items()]
        with tempfile.TemporaryDirectory() as out:
            t0 = time.perf_counter()
            cli = subprocess.run([sys.executable, "-m", "optplan.cli", "survey", str(path), "--out", out, *extra],
                                 capture_output=True, text=True, cwd=ROOT)
            ours.update(cli_exit=cli.returncode, wall_s=round(time.perf_counter() - t0, 1))
        flat = _flat(scene, result)
        for row in (ours, flat):
            row = {"scene": name, "gsd_cm": result.spec.gsd_cm, "clearance_m": scene.clearance, **row}
            rows.append(row)
            print(json.dumps(row), flush=True)
        ratio = flat["coverage"] / max(ours["coverage"] or 0.0, 1e-9)
        print(f"{name}: flat facade's coverage / optplan's = {ratio:.3f}", file=sys.stderr)
    faces.cleanup()
    notes = ("On this machine (2 shared cores). plan_s: optplan.survey() from a loaded scene to setpoints with the "
             f"photos and the coverage, median of {REPEATS} runs in one process (plan_s_runs: each); lanes_s, "
             "transits_s, minsnap_s, coverage_s: its stages in that run (minsnap_s: one trajectory of the whole flight"
             " and its setpoints; coverage_s: every view in frame, occlusion tested exactly until each point has its "
             "three counted views; gcp_s: the ground control markers; mission_s: mission.plan built, read back as "
             "QGroundControl does and replayed as PX4 flies it, and the coverage of the replay's photos). "
             "replay_photos, replay_coverage, replay_offset_m: the photos the replay takes (vehicle.params set, armed "
             "at the take-off point), their coverage and their largest distance to photos.csv. wall_s: `optplan survey"
             " SCENE --out DIR` as a command (Python's start, the imports, the DEM, plot.png, survey.png, "
             "preview.html and mission.kmz included)."
             " coverage: the fraction of the target's area seen by at least three photos inside the frame, at no worse"
             " than the GSD asked on the rock (incidence counted), within 60 degrees of the normal, unoccluded, two of"
             " them at least 10 degrees apart (docs/survey.md); worst_gsd_cm on the rock over the views that count; "
             "the lanes converge (gimbal yaw +-10 degrees); max_blur_px: speed at the photo times shutter over the "
             "photo's finest GSD; "
             "min_interval_s: between photos; flight_min: take-off, the trajectory, landing. min_clearance_m: the "
             "least exact distance of the trajectory (optplan) or of the lanes (flat facade) to the scene; the flat "
             "facade is not timed (its stations come from optplan's grid).")
    keys = list(dict.fromkeys(k for r in rows for k in r))
    rows = [{k: r.get(k, "") for k in keys} for r in rows]
    print(write_table("survey", rows, "optplan survey: the shipped survey scenes and faces of other shapes against a "
                      "flat facade", notes,
                      packages=("casadi", "numpy", "scipy", "shapely", "rasterio", "pyproj")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
