"""``optplan solvers``: the smoother's NLP solvers and minimum snap's QP solvers that work on this machine."""

from __future__ import annotations

import argparse
import json

__all__ = ["register"]


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solvers", help="list the NLP and QP solvers available here (for --smoother-solver, "
                       "--qp-solver)")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=_solvers)


def _solvers(args: argparse.Namespace) -> int:
    from optplan.minsnap import MinsnapSettings, available_qp_solvers
    from optplan.smoother import SmootherSettings, available_solvers

    found = {"smoother": {"default": SmootherSettings().solver, "available": list(available_solvers())},
             "minsnap": {"default": MinsnapSettings().qp_solver, "available": list(available_qp_solvers())}}
    if args.json:
        print(json.dumps(found, indent=2))
        return 0
    for stage, flag in (("smoother", "--smoother-solver"), ("minsnap", "--qp-solver")):
        names = [f"{n} (default)" if n == found[stage]["default"] else n for n in found[stage]["available"]]
        print(f"{stage} ({flag}): {', '.join(names)}")
    return 0
