"""``optplan solvers``: the smoother's NLP solvers and minimum snap's QP solvers that work on this machine, and the
smoother's experimental ones apart, with why."""

from __future__ import annotations

import argparse
import json
from typing import Any

__all__ = ["register"]


def register(sub: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = sub.add_parser("solvers", help="list the NLP and QP solvers that work here (for --smoother-solver, "
                       "--qp-solver), and the experimental ones")
    p.add_argument("--json", action="store_true", help="print them as JSON")
    p.set_defaults(func=_solvers)


def _solvers(args: argparse.Namespace) -> int:
    from optplan.minsnap import MinsnapSettings, available_qp_solvers
    from optplan.smoother import SmootherSettings, available_solvers
    from optplan.smoother.solvers import EXPERIMENTAL

    smoother = SmootherSettings()
    experimental = {n: EXPERIMENTAL[n] for n in available_solvers(experimental=True) if n in EXPERIMENTAL}
    found: dict[str, dict[str, Any]]  # printed as JSON: values of several types
    found = {"smoother": {"default": smoother.solver, "available": list(available_solvers()),
                          "experimental": experimental, "max_time_s": smoother.max_time_s},
             "minsnap": {"default": MinsnapSettings().qp_solver, "available": list(available_qp_solvers())}}
    if args.json:
        print(json.dumps(found, indent=2))
        return 0
    for stage, flag in (("smoother", "--smoother-solver"), ("minsnap", "--qp-solver")):
        names = [f"{n} (default)" if n == found[stage]["default"] else n for n in found[stage]["available"]]
        print(f"{stage} ({flag}): {', '.join(names)}")
        if stage == "smoother":
            print(f"  a smoothing stops at its time cap, {smoother.max_time_s:g} s, and then keeps the planner's path")
    if experimental:
        print("experimental smoother solvers (they run when named, under the same time cap):")
        for name, why in experimental.items():
            print(f"  {name}: {why}")
    return 0
