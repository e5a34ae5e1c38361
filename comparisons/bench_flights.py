"""Benchmark: surveys bigger than a battery, split into flights (``optplan survey`` with ``max_flight_min``).

Problem measured: from a scene whose survey one battery cannot fly to flights that each fit it (``max_flight_min``
less the 20 % reserve), each planned, checked and its mission replayed as PX4 flies it, their photos covering the
target together (``docs/survey.md``, Several flights):

- ``sea-cliff-survey`` at 0.5 cm/px on the scene's 30-minute battery, beside the same survey in one flight (the
  battery lifted to 120 minutes: what the split costs in planning time and flight time);
- ``big-face`` (``comparisons/survey_faces.py``: 300 m x 80 m of a 70 degree face on a 2 m DEM, 1 cm/px, passes at 0
  and -30 degrees, a 30-minute battery), beside it in one flight;
- ``long-wall`` (a 24 m box face, slow lanes: a 1/250 s shutter, 90/80 % overlap) on batteries of 8 to 2.1 minutes:
  1 to 5 flights;
- ``resume``: the sea cliff's split survey resumed from the middle of its first flight (``--resume DIR
  --from-photo N``).

Each case runs in a process of its own (its peak resident memory measured there: ``maxrss_mb``, the imports and the
DEM included); ``plan_s`` is :func:`optplan.survey` from a loaded scene, one run. Run: ``python -m
comparisons.bench_flights`` (writes ``results/flights.csv`` and ``.md``).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from comparisons._report import write_table

ROOT = Path(__file__).resolve().parent.parent
CLIFF = ROOT / "scenes" / "sea-cliff-survey.yaml"
SLOW = {"front": 0.9, "side": 0.8, "shutter_s": 0.004}
CASES: tuple[tuple[str, dict[str, Any]], ...] = (
    ("sea-cliff-survey", {"gsd_cm": 0.5}), ("sea-cliff-survey", {"gsd_cm": 0.5, "max_flight_min": 120}),
    ("big-face", {}), ("big-face", {"max_flight_min": 120}),
    *(("long-wall", {**SLOW, "max_flight_min": m}) for m in (8.0, 5.0, 3.0, 2.5, 2.1)),
    ("resume", {"gsd_cm": 0.5}))
"""The scenes and what changes from their survey section."""


def _scene(name: str, folder: Path) -> Any:
    import apf
    from comparisons.survey_faces import big_face, long_wall

    if name == "big-face":
        return apf.load_scene(big_face(folder))
    if name == "long-wall":
        return apf.scene_from_dict(long_wall(), source=str(folder / "long-wall.yaml"))
    return apf.load_scene(CLIFF)


def _case(k: int) -> dict[str, Any]:
    """Run case ``k`` in this process and return its row."""
    from optplan import survey
    from optplan.photogrammetry import read_resume, survey_spec, write_survey

    name, overrides = CASES[k]
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        scene = _scene(name, folder)
        resume, kept = None, 0
        if name == "resume":
            first = survey(scene, **overrides)
            write_survey(first, folder / "split", plot=False)
            stop = 1 + len(first.flights[0].photos or ()) // 2
            spec = survey_spec(scene.survey, scene.source, **overrides)
            resume = read_resume(folder / "split", stop, scene, spec)
            kept = len(resume.photos)
        t0 = time.perf_counter()
        result = survey(scene, resume=resume, **overrides)
        plan_s = time.perf_counter() - t0
    s = result.survey_summary()
    flights = s.get("flights") or [{"flight_time_s": s.get("flight_time_s", float("nan")), "battery": (
        s["flight_time_s"] / 60 / result.spec.max_flight_min if result.spec.max_flight_min else None)}]
    replays = [f["mission"]["replay"] for f in s.get("flights", []) if "mission" in f] or (
        [s["mission"]["replay"]] if isinstance(s.get("mission"), dict) else [])
    return {"scene": name, "gsd_cm": result.spec.gsd_cm, "battery_min": result.spec.max_flight_min,
            "status": result.status.value, "plan_s": round(plan_s, 2),
            "maxrss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024),
            "lanes": s.get("lanes", {}).get("count"), "flights": len(flights), "photos": s.get("photos"),
            "photos_kept": kept or "", "flight_min": " ".join(f"{f['flight_time_s'] / 60:.1f}" for f in flights),
            "battery_used": " ".join(f"{f['battery']:.0%}" if f.get("battery") else "-" for f in flights),
            "total_min": round(sum(f["flight_time_s"] for f in flights) / 60, 1),
            "coverage": round(s.get("coverage", float("nan")), 4),
            "replayed_coverage": round(s.get("replayed_coverage", replays[0]["coverage"] if replays else float("nan")),
                                       4),
            "replay_offset_m": round(max(r["max_photo_offset_m"] for r in replays), 2) if replays else "",
            "minsnap_s": round(result.timings_s.get("minsnap", float("nan")), 2),
            "coverage_s": round(result.timings_s.get("coverage", float("nan")), 2),
            "mission_s": round(result.timings_s.get("mission", float("nan")), 2)}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--case", type=int, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case is not None:
        print(json.dumps(_case(args.case)))
        return 0
    rows = []
    for k in range(len(CASES)):
        run = subprocess.run([sys.executable, "-m", "comparisons.bench_flights", "--case", str(k)],
                             capture_output=True, text=True, cwd=ROOT)
        if run.returncode != 0:
            raise SystemExit(f"case {k} {CASES[k]} failed:\n{run.stderr[-3000:]}")
        row = json.loads(run.stdout.strip().splitlines()[-1])
        rows.append(row)
        print(json.dumps(row), flush=True)
    notes = ("On this machine (2 shared cores), each case in a fresh process. plan_s: optplan.survey() from a loaded "
             "scene, every flight planned (transits, minimum snap, the photos and their coverage, the mission built, "
             "read back and replayed as PX4 flies it), one run; minsnap_s, coverage_s, mission_s: its stages "
             "(summed over every flight tried). maxrss_mb: the process's peak resident memory (Python, the imports, "
             "the DEM, the survey). flight_min: each flight, take-off to landing; battery_used: its share of "
             "max_flight_min (each must stay within 1 - reserve = 80 %); total_min: all the flights. coverage: of "
             "every photo (and the photos kept, after a resume); replayed_coverage: of the photos the flights' "
             "missions take replayed as PX4 flies them; replay_offset_m: their largest distance to photos.csv. "
             "The one-flight rows (battery lifted to 120 min) are the same survey unsplit.")
    print(write_table("flights", rows, "optplan survey: surveys bigger than a battery, split into flights", notes,
                      packages=("casadi", "numpy", "scipy", "rasterio", "pyproj")))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
