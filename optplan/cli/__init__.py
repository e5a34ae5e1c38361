"""The ``optplan`` command line. Each sub-command lives in a module ``optplan/cli/<name>_cmd.py`` with a
``register(subparsers)`` function; every such module is found and registered here.

Exit codes: 0 success, 1 a plan, flight or stream that ran but failed (its status says why), 2 bad input, 130
interrupted (Ctrl-C). No input gives a traceback: an unexpected exception is reported in one line (exit 1).
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import logging
import os
import pkgutil
import re
import sys
from collections.abc import Sequence
from typing import Any

from apf import SceneError
from optplan.errors import OptplanError

__all__ = ["main"]


def _command_modules() -> list[str]:
    return sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name.endswith("_cmd"))


_NEGATIVE = re.compile(r"^-(\.?\d|inf|nan)", re.IGNORECASE)
"""A value that begins like a negative number (``-1,2,1``, ``-.5``, ``-inf``), which argparse would take for an
option (the option's own check then refuses what it cannot take)."""


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("optplan")
    except PackageNotFoundError:       # a source tree that was never installed
        return "unknown"


class _Version(argparse.Action):
    """``--version``: print the installed package's version and exit (looked up only when asked)."""

    def __init__(self, option_strings: list[str], dest: str = argparse.SUPPRESS, **kwargs: Any) -> None:
        super().__init__(option_strings, dest=dest, default=argparse.SUPPRESS, nargs=0, **kwargs)

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: str | Sequence[Any] | None, option_string: str | None = None) -> None:
        sys.stdout.write(f"optplan {_version()}\n")
        parser.exit()


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose "invalid choice" error suggests the closest choice (``optplan plann``: did you mean
    'plan'?; ``--planner sx``: did you mean 'sz'?). Sub-command parsers are of the same class."""

    def _check_value(self, action: argparse.Action, value: object) -> None:
        try:
            super()._check_value(action, value)
        except argparse.ArgumentError as e:
            choices = [str(c) for c in action.choices or ()]
            close = difflib.get_close_matches(str(value), choices, n=1, cutoff=0.6)
            if not close:
                raise
            raise argparse.ArgumentError(action, f"{e.message}; did you mean {close[0]!r}?") from None


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="optplan", description="Reference-trajectory planner for quadrotors: "
                                     "sigmoid potential field, gradient-descent planners, smoothing NLP, "
                                     "minimum-snap QP, PX4 setpoints.")
    parser.add_argument("-v", "--verbose", action="count", default=0, help="more log output (-vv for debug)")
    parser.add_argument("--version", action=_Version, help="print the version and exit")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _command_modules():
        importlib.import_module(f"{__name__}.{name}").register(sub)
    for p in sub.choices.values():      # -v also after the sub-command: `optplan plan -v`; the counts add up
        p.add_argument("-v", "--verbose", dest="verbose_after", action="count", default=0,
                       help="more log output (-vv for debug)")
    return parser


def _sub_parsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices)
    return {}


def _join_negative_values(parser: argparse.ArgumentParser, argv: list[str]) -> list[str]:
    """``--start -1,2,1`` -> ``--start=-1,2,1`` for every option that takes a value, in every sub-command, so that
    argparse does not read a value beginning with a minus sign as an option."""
    takes_value = {o for p in (parser, *_sub_parsers(parser).values()) for a in p._actions if a.nargs != 0
                   for o in a.option_strings if o.startswith("--")}
    out: list[str] = []
    i = 0
    while i < len(argv):
        if argv[i] in takes_value and i + 1 < len(argv) and _NEGATIVE.match(argv[i + 1]):
            out.append(f"{argv[i]}={argv[i + 1]}")
            i += 2
        else:
            out.append(argv[i])
            i += 1
    return out


def _refuse_unknown(parser: argparse.ArgumentParser, args: argparse.Namespace, extras: list[str]) -> None:
    """argparse's "unrecognized arguments" error, with the sub-command's closest option as a suggestion
    (``--planer`` -> "did you mean --planner?"); exits with status 2."""
    sub = _sub_parsers(parser).get(args.command, parser)
    options = [o for a in sub._actions for o in a.option_strings if o.startswith("--")]
    hints = []
    for token in extras:
        if token.startswith("--"):
            close = difflib.get_close_matches(token.split("=", 1)[0], options, n=1, cutoff=0.6)
            if close:
                hints.append(f"{token.split('=', 1)[0]}: did you mean {close[0]}?")
    message = f"unrecognized arguments: {' '.join(extras)}"
    sub.error(message + (f" ({'; '.join(hints)})" if hints else ""))


def _refuse_empty_values(parser: argparse.ArgumentParser, args: argparse.Namespace) -> None:
    """argparse gives ``[]`` for ``--rate=--`` (``--`` ends the options) where one value was expected: refuse it as
    argparse refuses a missing value (exit 2)."""
    sub = _sub_parsers(parser).get(args.command, parser)
    for action in sub._actions:
        value = getattr(args, action.dest, None)
        given = value if isinstance(action, argparse._AppendAction) and isinstance(value, list) else [value]
        if action.nargs is None and action.option_strings and [] in given:
            sub.error(f"argument {'/'.join(action.option_strings)}: expected one argument, got '--'")


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    os.environ.setdefault("MPLBACKEND", "Agg")
    parser = build_parser()
    argv = _join_negative_values(parser, list(sys.argv[1:] if argv is None else argv))
    args, extras = parser.parse_known_args(argv)
    if extras:
        _refuse_unknown(parser, args, extras)
    _refuse_empty_values(parser, args)
    level = logging.WARNING - 10 * min(args.verbose + getattr(args, "verbose_after", 0), 2)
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
