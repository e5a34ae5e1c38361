"""The ``optplan`` command line. Each sub-command lives in a module ``optplan/cli/<name>_cmd.py`` with a
``register(subparsers)`` function; every such module is found and registered here.

Exit codes: 0 success, 1 a plan, flight or stream that ran but failed (its status says why), 2 bad input, 130
interrupted (Ctrl-C). No input gives a traceback: an unexpected exception is reported in one line (exit 1).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import pkgutil
import sys

from apf import SceneError
from optplan.errors import OptplanError

__all__ = ["main"]


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name.endswith("_cmd"))


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="optplan", description="Reference-trajectory planner for quadrotors: "
                                     "sigmoid potential field, gradient-descent planners, smoothing NLP, "
                                     "minimum-snap QP, PX4 setpoints.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _command_modules():
        importlib.import_module(f"{__name__}.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    args = parser.parse_args(argv)
    level = logging.WARNING - 10 * min(args.verbose, 2)
    logging.basicConfig(level=level, format="%(levelname)s %(name)s: %(message)s", stream=sys.stderr)
    try:
        return int(args.func(args) or 0)
    except SceneError as e:
        print(f"optplan {args.command}: error: {e}", file=sys.stderr)
        return 2
    except OptplanError as e:  # bad input (2), or a run that failed in a way its status could not carry (1)
        print(f"optplan {args.command}: error: {e}", file=sys.stderr)
        return e.exit_code
    except KeyboardInterrupt:
        print(f"optplan {args.command}: interrupted (nothing written that could be flown)", file=sys.stderr)
        return 130
    except OSError as e:        # a file or folder the command had to read or write
        where = f"{e.filename}: " if e.filename else ""
        print(f"optplan {args.command}: error: {where}{e.strerror or e}", file=sys.stderr)
        return 2
    except Exception as e:      # a bug: one line, not a traceback (-vv shows it)
        logging.getLogger(__name__).debug("internal error", exc_info=True)
        text = " ".join(str(e).split())[:300]
        print(f"optplan {args.command}: internal error ({type(e).__name__}: {text}); this is a bug in optplan, "
              "please report it with the command line (-vv shows the traceback)", file=sys.stderr)
        return 1


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
