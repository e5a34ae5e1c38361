"""``optplan survey SCENE``: photographs of a face for photogrammetry in one flight, into an output folder
(``docs/survey.md``)."""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from optplan.cli.common import add_planner_argument, count_noun, stdout_to_stderr
from optplan.cli.fly_cmd import add_flight_arguments, check_flight_options, flight_settings

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("survey", help="photograph a face for photogrammetry: lanes at the GSD, one safe flight, "
                       "photos.csv, mission.plan, survey.png")
    p.add_argument("scene", help="scene file (YAML/JSON) with a survey section")
    p.add_argument("--out", metavar="DIR", help="output folder (default: out/<scene name>/)")
    p.add_argument("--vehicle", default=None, metavar="NAME|FILE",
                   help="vehicle profile: px4-default, intel-aero or a YAML file (default: the scene's, else "
                        "px4-default)")
    p.add_argument("--camera", default=None, metavar="NAME",
                   help="camera profile (sony-a6000-16mm, sony-a7r4-35mm, sony-ilx-lr1-24mm; dji-p4p and "
                   "zenmuse-p1-35mm need a DJI aircraft; default: the scene's, else sony-a6000-16mm)")
    p.add_argument("--gsd", type=float, default=None, metavar="CM", help="worst GSD accepted, cm/px (default: the "
                   "scene's gsd_cm)")
    p.add_argument("--overlap", default=None, metavar="F,S", help="front and side overlap, fractions (e.g. 0.75,0.65)")
    p.add_argument("--convergence", type=float, default=None, metavar="DEG",
                   help="convergent views: the gimbal's yaw off the face on alternate lanes, +- DEG (default: the "
                   "scene's convergence_deg, else 10; 0: every photo faces the face)")
    p.add_argument("--pitches", default=None, metavar="DEG[,DEG]", help="gimbal pitch of each pass, degrees "
                   "(0 horizontal, negative down; e.g. 0,-30)")
    p.add_argument("--min-views", type=int, default=None, metavar="N",
                   help="unoccluded views at the GSD on the rock a covered point needs, 2..10 (default: the scene's "
                   "min_views, else 3)")
    p.add_argument("--shutter", type=float, default=None, metavar="S",
                   help="exposure time of the camera, s (default: the camera's; a shorter one lets the lanes fly "
                   "faster within half a pixel of blur)")
    p.add_argument("--max-flight-min", type=float, default=None, metavar="MIN",
                   help="longest flight the battery allows, minutes (default: the scene's max_flight_min, else none)")
    p.add_argument("--reserve", type=float, default=None, metavar="FRACTION",
                   help="fraction of max_flight_min kept in reserve (default: the scene's reserve, else 0.2); a "
                   "longer survey is split into flights, flight-1/ ...")
    p.add_argument("--resume", default=None, metavar="DIR",
                   help="resume the survey planned in DIR (its --out folder) from photo --from-photo N: photos "
                   "before N are kept, the rest is planned again from the start")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--from-photo", type=int, default=None, metavar="N",
                       help="with --resume: the number of the first photo not taken (photo_000N.jpg of DIR's geo.txt)")
    where.add_argument("--from-log", default=None, metavar="ULG",
                       help="with --resume: the PX4 flight log (.ulg) of the flight that stopped: the photos it took")
    add_planner_argument(p, "planner of the transits that a straight line cannot fly (default auto)")
    p.add_argument("--rate", type=float, default=50.0, metavar="HZ", help="setpoint rate (default 50)")
    p.add_argument("--home", default=None, metavar="LAT,LON,ALT",
                   help="geodetic position of the scene's ENU origin for mission.plan (default: the scene's origin)")
    p.add_argument("--fly", action="store_true",
                   help="fly the survey in the RotorPy simulator (pip install 'optplan[sim]'), report where the "
                   "photos were taken as flown; a failed flight fails the survey")
    add_flight_arguments(p)
    p.add_argument("--rehearse", nargs="?", const="full", default=None, choices=("full", "quick"),
                   help="rehearse the photos: render them from the scene, reconstruct them with COLMAP (pip install "
                   "'optplan[rehearsal]'), write rehearsal.json, rehearsal.png; 'quick' at half the resolution "
                   "(default: only when the scene's survey.rehearsal asks for a result, then full)")
    p.add_argument("--rehearse-threads", type=int, default=-1, metavar="N",
                   help="threads of the rehearsal's renders and COLMAP (default -1: every core; 1: the same model "
                   "and verdict on every run)")
    p.add_argument("--json", action="store_true", help="print summary.json to stdout")
    p.add_argument("--plot", action=argparse.BooleanOptionalAction, default=True,
                   help="draw plot.png and survey.png (default; --no-plot skips them)")
    p.add_argument("--preview", action=argparse.BooleanOptionalAction, default=True,
                   help="write preview.html, the survey in a browser (default; --no-preview skips it)")
    p.set_defaults(func=_survey)


def _overrides(args: argparse.Namespace) -> dict[str, Any]:
    from optplan.cli.common import parse_vector
    from optplan.errors import InputError

    out: dict[str, Any] = {"gsd_cm": args.gsd, "camera": args.camera, "max_flight_min": args.max_flight_min,
                           "reserve": args.reserve, "shutter_s": args.shutter, "convergence_deg": args.convergence,
                           "min_views": args.min_views}
    if args.overlap is not None:
        values = parse_vector(args.overlap, "--overlap")
        if len(values) != 2 or not all(math.isfinite(v) for v in values):
            raise InputError("command line", "--overlap", args.overlap, "expected two fractions F,S (e.g. 0.75,0.65)")
        out["front"], out["side"] = values
    if args.pitches is not None:
        out["pitches_deg"] = tuple(parse_vector(args.pitches, "--pitches"))
        if not all(math.isfinite(v) for v in out["pitches_deg"]):
            raise InputError("command line", "--pitches", args.pitches, "expected gimbal pitches, degrees, e.g. 0,-30")
    return out


def _survey(args: argparse.Namespace) -> int:
    from apf import load_scene
    from optplan._names import safe_component
    from optplan.cli.common import check_rate, parse_vector
    from optplan.errors import InputError
    from optplan.folder import folder_lock
    from optplan.photogrammetry import read_resume, survey, survey_spec, write_survey
    from optplan.pipeline import PlanSettings
    from optplan.setpoints.mission import Home

    check_flight_options(args)
    check_rate(args.rate)
    home = Home.of(parse_vector(args.home, "--home")) if args.home else None
    scene = load_scene(args.scene)
    settings = PlanSettings(planner=args.planner, rate_hz=args.rate, flight=flight_settings(args) if args.fly else None)
    rehearsal = None
    if args.rehearse is None and args.rehearse_threads != -1:
        raise InputError("optplan survey", "--rehearse-threads", args.rehearse_threads, "given without --rehearse")
    if args.rehearse is not None:
        from optplan.rehearsal import RehearsalSettings

        kind = RehearsalSettings.quick if args.rehearse == "quick" else RehearsalSettings
        rehearsal = kind(threads=args.rehearse_threads)
    overrides = _overrides(args)
    out = Path(args.out) if args.out else Path("out") / safe_component(scene.name)
    if out.exists() and not out.is_dir():
        raise InputError("output folder", "--out", str(out), "exists and is not a folder: choose another --out")
    given = "--from-photo" if args.from_photo is not None else "--from-log" if args.from_log is not None else None
    if (args.resume is None) != (given is None):
        raise InputError("command line", "--resume" if args.resume is None else "--from-photo", None, "give both "
                         "--resume DIR and --from-photo N (the first photo not taken) or --from-log FLIGHT.ulg")
    if args.resume is not None and out.resolve() == Path(args.resume).resolve():
        raise InputError("command line", "--out", str(out), "is the folder being resumed: give the resumed survey "
                         "another --out (the photos taken are those of --resume's folder)")
    print(f"optplan survey: {scene.name} ({count_noun(len(scene.obstacles), 'obstacle')}) ...", file=sys.stderr)
    with stdout_to_stderr():    # bad input is refused here, before the folder exists
        spec = survey_spec(scene.survey, scene.source, **overrides)
        resume = None
        if args.resume is not None:
            resume = read_resume(args.resume, args.from_photo, scene, spec, args.from_log)
            if args.from_log is not None:
                print(f"optplan survey: {args.from_log}: the flight took the photos up to photo_"
                      f"{resume.first_photo - 1:04d}.jpg; resuming from photo {resume.first_photo}", file=sys.stderr)
        result = survey(scene, settings, vehicle=args.vehicle, home=home, spec=spec, resume=resume,
                        rehearsal=rehearsal)
    with folder_lock(out), stdout_to_stderr():
        written = write_survey(result, out, plot=args.plot, preview=args.preview)
    summary = json.loads((out / "summary.json").read_text())
    if args.json:
        print(json.dumps(summary, indent=2))
    _report(summary["survey"], result.success)
    print(f"optplan survey: wrote {', '.join(p.name for p in written)} to {out}", file=sys.stderr)
    return 0 if result.success else 1


def _number(v: object, fmt: str) -> str:
    """``v`` formatted, or ``-`` where the survey has no such number (nothing covered: no worst GSD)."""
    return format(v, fmt) if isinstance(v, int | float) and math.isfinite(v) else "-"


def _report_rehearsal(s: dict[str, Any]) -> None:
    if "rehearsal" in s:
        r = s["rehearsal"]
        done = ", ".join(f"{v:.2f} at {k.replace('_per_m2', '')}/m^2" for k, v in r["completeness"].items())
        print(f"optplan survey: rehearsal (rendered photos, COLMAP): {r['registered']}/{r['photos']} registered, "
              f"{r['points']:,} points, target complete {done or '-'}: {r['status']} (rehearsal.json, rehearsal.png)",
              file=sys.stderr)


def _report(s: dict[str, Any], success: bool) -> None:
    """The survey's lines on stderr, from the ``survey`` key of ``summary.json``."""
    line = "ok" if success else f"FAILED: {s['status']} ({s['reason']})"
    print(f"optplan survey: {line}", file=sys.stderr)
    if "lanes" in s:
        ln = s["lanes"]
        print(f"optplan survey: {ln['count']} lanes at {ln['standoff_m']:.1f} m, {ln['speed_mps']:.2f} m/s; "
              f"target {s['target']['area_m2']:.0f} m^2", file=sys.stderr)
    if s.get("photos"):
        t = s["timings_s"]
        print(f"optplan survey: {s['photos']} photos, coverage {_number(s.get('coverage'), '.3f')} (asked "
              f"{s['coverage_required']:g}), worst GSD {_number(s.get('worst_gsd_cm'), '.2f')} cm/px, blur "
              f"{_number(s.get('max_blur_px'), '.2f')} px, {'flights' if 'flights' in s else 'flight'} "
              f"{_number(s.get('flight_time_s', 0) / 60, '.1f')} min{' in all' if 'flights' in s else ''}; "
              f"planned in {t['total'] - t.get('flight', 0.0):.1f} s"
              + (f" (RotorPy flew it in {t['flight']:.0f} s)" if "flight" in t else ""), file=sys.stderr)
    if s.get("photos_kept"):
        print(f"optplan survey: resumed: {s['photos_kept']} photos kept (kept.csv), the new ones numbered from "
              f"photo_{s['first_photo']:04d}.jpg; the coverage counts both", file=sys.stderr)
    for f in s.get("flights", []):
        battery = f" ({f['battery']:.0%} of the battery)" if f.get("battery") else ""
        print(f"optplan survey: {f['folder']}/: {f['photos']} photos from photo_{f['first_photo']:04d}.jpg, "
              f"{f['lanes']} lanes, {f['flight_time_s'] / 60:.1f} min{battery}", file=sys.stderr)
    if s.get("flights"):
        print(f"optplan survey: fly the {len(s['flights'])} flights in order, each from its own folder (export, "
              "stream, replay each flight-k/), a fresh battery for each", file=sys.stderr)
    if "flown" in s:
        f = s["flown"]
        print(f"optplan survey: as flown in RotorPy: photos within {_number(f.get('max_photo_offset_m'), '.4f')} m "
              f"of plan, coverage {_number(f.get('coverage'), '.3f')}", file=sys.stderr)
    missions = [(f"{f['folder']}/", f["mission"]) for f in s.get("flights", []) if "mission" in f] or (
        [("", s["mission"])] if isinstance(s.get("mission"), dict) else [])
    for where, m in missions:
        r = m["replay"]
        print(f"optplan survey: {where}mission.plan replayed as PX4 flies it: {r['photos']} photos within "
              f"{_number(r.get('max_photo_offset_m'), '.2f')} m of photos.csv, coverage "
              f"{_number(r['coverage'], '.3f')}; {m['datum']}", file=sys.stderr)
    if "replayed_coverage" in s and (len(missions) > 1 or s.get("photos_kept")):
        kept = " with the photos kept" if s.get("photos_kept") else ""
        print(f"optplan survey: the replayed photos together{kept} cover {s['replayed_coverage']:.3f}",
              file=sys.stderr)
    if missions:
        m = missions[0][1]
        params = ", ".join(f"{k} = {v:g}" for k, v in m["vehicle_parameters"].items())
        print(f"optplan survey: set on the vehicle before flying it (vehicle.params; a mission cannot): {params} "
              "(docs/px4-mission.md)", file=sys.stderr)
    elif isinstance(s.get("mission"), str):
        print(f"optplan survey: mission.plan {s['mission']}", file=sys.stderr)
    _report_rehearsal(s)
    if s.get("gcp"):
        print(f"optplan survey: {len(s['gcp'])} ground control markers suggested (gcp.csv): "
              + "; ".join(f"{g['id']} on the {g['on']} at {g['x']:.1f}, {g['y']:.1f}, {g['z']:.1f} m, in "
                          f"{g['photos']} photos" for g in s["gcp"]), file=sys.stderr)
