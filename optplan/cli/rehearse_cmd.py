"""``optplan rehearse DIR``: a survey's photos rendered from the scene and reconstructed by COLMAP, to know before
flying that they make a model (``optplan.rehearsal``, ``docs/rehearsal.md``)."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

__all__ = ["register", "add_rehearsal_arguments", "rehearsal_settings"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("rehearse", help="render a survey's photos from the scene and reconstruct them with COLMAP: "
                       "registered photos, points, error to the true surface, completeness, holes, doming")
    p.add_argument("folder", metavar="DIR", help="an `optplan survey` output folder (one flight or all of them)")
    add_rehearsal_arguments(p)
    p.add_argument("--require", type=float, default=None, metavar="FRACTION",
                   help="exit 1 unless this share of the target reaches 3 points/m^2 (default: the scene's "
                   "survey.rehearsal.min_complete, else none)")
    p.add_argument("--json", action="store_true", help="print rehearsal.json to stdout")
    p.set_defaults(func=_rehearse)


def add_rehearsal_arguments(p: argparse.ArgumentParser) -> None:
    """The rendering and reconstruction options (shared with ``optplan survey --rehearse``)."""
    p.add_argument("--quick", action="store_true", help="half the resolution and features: an answer in seconds "
                   "(fewer points: a lower bound on the model's density)")
    p.add_argument("--width", type=int, default=None, metavar="PX",
                   help="width of the rendered photos, pixels (default 960; 480 with --quick)")
    p.add_argument("--features", type=int, default=None, metavar="N", help="most SIFT features a photo "
                   "(default 8192, COLMAP's; 2048 with --quick)")
    p.add_argument("--matching", default="auto", choices=("auto", "poses", "exhaustive"),
                   help="pairs matched: from the planned poses, every pair, or auto (every pair up to 20 photos)")
    p.add_argument("--seed", type=int, default=0, help="seed of the rock texture and of COLMAP (default 0)")
    p.add_argument("--texture", default=None, metavar="GEOTIFF",
                   help="an orthophoto (GeoTIFF, any CRS) draped on the ground instead of the procedural texture")
    p.add_argument("--cache", default=None, metavar="DIR",
                   help="folder of cached renders (default: $XDG_CACHE_HOME/optplan/renders)")
    p.add_argument("--no-cache", action="store_true", help="render every photo again, and keep none")
    p.add_argument("--threads", type=int, default=-1, metavar="N",
                   help="threads of the renders and of COLMAP (default -1: every core; 1: the same model and "
                   "verdict on every run for a seed, COLMAP's threads making runs differ a little)")


def rehearsal_settings(args: argparse.Namespace) -> Any:
    from optplan.rehearsal import RehearsalSettings, default_cache

    kw: dict[str, Any] = {"matching": args.matching, "seed": args.seed, "threads": args.threads,
                          "cache": None if args.no_cache else (Path(args.cache) if args.cache else default_cache())}
    if args.width is not None:
        kw["width_px"] = args.width
    if args.features is not None:
        kw["max_features"] = args.features
    return RehearsalSettings.quick(**kw) if args.quick else RehearsalSettings(**kw)


def _rehearse(args: argparse.Namespace) -> int:
    from optplan.rehearsal import RehearsalRequirement, load_orthophoto, rehearse
    from optplan.rehearsal.run import open_survey_folder

    settings = rehearsal_settings(args)
    folder = open_survey_folder(args.folder)
    requirement = folder.requirement
    if args.require is not None:
        requirement = RehearsalRequirement(args.require, source="command line", key="--require")
    texture = None if args.texture is None else load_orthophoto(args.texture, folder.site.scene, settings.seed)

    def progress(message: str) -> None:
        print(f"optplan rehearse: {message}", file=sys.stderr, flush=True)

    result = rehearse(folder, settings, texture=texture, requirement=requirement, progress=progress)
    out = result.summary()
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        d = out["distance_to_surface_m"]
        c = out["completeness"]
        print(f"rehearsal of {folder.path}: {result.registered}/{result.photos} photos registered, "
              f"{result.points:,} points, reprojection {result.reprojection_px:.2f} px")
        if "median" in d:
            print(f"  points to the true surface: median {100 * d['median']:.1f} cm, 95 % {100 * d['p95']:.1f} cm "
                  f"({d['points_on_target']:,} on the target); bend over the face "
                  f"{100 * out['doming']['bend_m']:.1f} cm")
            print("  target complete at " + ", ".join(f"{k.replace('_per_m2', '')}/m^2: {v:.3f}"
                                                       for k, v in c.items()))
        for k, h in enumerate(out["holes"][:3]):
            print(f"  hole {k + 1}: {h['area_m2']:.1f} m^2 about {h['at']['enu_m']} m (ENU)")
        print(f"  {result.status.value}: {result.reason}")
        print(f"  wrote rehearsal.json, rehearsal.png and rehearsal/ (sparse model) to {folder.path}")
    return 0 if result.ok else 1
