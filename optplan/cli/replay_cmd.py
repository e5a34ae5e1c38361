"""``optplan replay DIR``: a survey folder's ``mission.plan`` flown as PX4's mission logic flies it, the photos it
takes against ``photos.csv`` (``optplan.px4.replay``)."""

from __future__ import annotations

import argparse
import json

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("replay", help="fly a survey folder's mission.plan as PX4's mission logic does: the photos it "
                       "takes, where, at which pitch, and their coverage")
    p.add_argument("folder", metavar="DIR", help="an `optplan survey` output folder")
    p.add_argument("--params", metavar="FILE", default=None, help="the vehicle's PX4 parameters, a QGroundControl "
                   "parameter file (default: the folder's vehicle.params, what the mission needs)")
    p.add_argument("--px4-defaults", action="store_true", help="replay on a vehicle left at PX4's defaults")
    p.add_argument("--arm", metavar="DX,DY,DZ", default=None, help="where the vehicle is armed, metres east, north "
                   "and up of the take-off point's ground (default: there)")
    p.add_argument("--json", action="store_true", help="print the replay as JSON")
    p.set_defaults(func=_replay)


def _replay(args: argparse.Namespace) -> int:
    import numpy as np

    from optplan.cli.common import parse_vector
    from optplan.errors import InputError
    from optplan.photogrammetry.mission import replay_folder
    from optplan.px4.parameters import read_params_file

    if args.params and args.px4_defaults:
        raise InputError("command line", "--params", args.params, "give --params or --px4-defaults, not both")
    params = {} if args.px4_defaults else (read_params_file(args.params) if args.params else None)
    arm = None
    if args.arm:
        offset = np.asarray(parse_vector(args.arm, "--arm"), dtype=float)
        if offset.shape != (3,):
            raise InputError("command line", "--arm", args.arm, "expected DX,DY,DZ in metres")
        arm = offset
    result = replay_folder(args.folder, params, arm)
    r, out = result.replay, result.summary()
    if args.json:
        print(json.dumps(out, indent=2))
        return 0 if result.ok else 1
    asked = ("asked of the survey's flights together, not of one" if result.required is None
             else f"asked {result.required:g}")
    print(f"replayed as PX4 flies it: {len(r.shots)} of {len(result.offsets_m)} photos, coverage "
          f"{result.coverage.fraction:.3f} (planned {result.planned_coverage:.3f}, {asked}), "
          f"photos within {out['max_photo_offset_m']:.2f} m of photos.csv, pitch off by at most "
          f"{out['max_pitch_error_deg']:g} deg, camera heading by at most {out['max_heading_error_deg']:.2f} deg: "
          f"{'ok' if result.ok else 'NOT as planned'}")
    if r.refused:
        print(f"PX4 refuses the mission: {r.refused}")
    for line in r.events[:10]:
        print(f"  {line}")
    if len(r.events) > 10:
        print(f"  ... and {len(r.events) - 10} more")
    return 0 if result.ok else 1
