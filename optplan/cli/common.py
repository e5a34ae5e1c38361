"""Arguments and helpers shared by several sub-commands."""

from __future__ import annotations

import argparse
import contextlib
import ctypes
import os
import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from apf import Scene, load_scene
from optplan.errors import InputError

__all__ = ["add_scene_arguments", "scene_from_args", "parse_vector", "count_noun", "save_figure",
           "stdout_to_stderr"]


def count_noun(n: int, noun: str) -> str:
    """``1 obstacle``, ``2 obstacles``, ``0 obstacles``."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def parse_vector(text: str, option: str) -> list[float]:
    """``"1,2,3"`` -> ``[1.0, 2.0, 3.0]``; an :class:`InputError` naming the option otherwise."""
    try:
        return [float(v) for v in text.split(",")]
    except ValueError as e:
        raise InputError("command line", option, text, "expected comma-separated numbers, e.g. 1,2,1.5") from e


def check_rate(rate: float) -> None:
    """Refuse a ``--rate`` PX4 cannot take (:class:`~optplan.errors.InputError` naming the option)."""
    from optplan.errors import InputError
    from optplan.setpoints.sampling import MAX_RATE_HZ, MIN_RATE_HZ

    if not MIN_RATE_HZ < rate <= MAX_RATE_HZ:
        raise InputError("command line", "--rate", rate, f"expected a setpoint rate above {MIN_RATE_HZ:g} Hz "
                         f"(PX4 leaves OFFBOARD below it) and at most {MAX_RATE_HZ:g} Hz, e.g. 50")


def save_figure(fig: Any, path: str | os.PathLike[str], option: str, **savefig_kwargs: Any) -> Path:
    """Save a matplotlib figure to exactly ``path`` (never ``path.png``: the format is the suffix's, PNG without one)
    and close it; returns the path.

    A suffix matplotlib cannot write, or a write that fails (no space left, ``/dev/full``, a folder, no permission)
    is an :class:`InputError` naming ``option``, the file and the system's reason, never a success; a file this call
    created is removed again when the write fails.
    """
    out = Path(path)
    try:
        fmt = out.suffix.lstrip(".").lower() or "png"
        supported = fig.canvas.get_supported_filetypes()
        if fmt not in supported:
            raise InputError("command line", option, str(out), f"matplotlib cannot write a .{fmt} file: give one of "
                             f"{', '.join('.' + k for k in sorted(supported))}, e.g. {out.stem or 'figure'}.png")
        existed = os.path.lexists(out)
        try:
            out.parent.mkdir(parents=True, exist_ok=True)
            fig.savefig(out, format=fmt, **savefig_kwargs)
        except OSError as e:
            if not existed and out.is_file():
                with contextlib.suppress(OSError):
                    out.unlink()
            raise InputError("command line", option, str(out), f"cannot be written ({e.strerror or e})") from e
    finally:
        import matplotlib.pyplot as plt

        plt.close(fig)
    return out


def add_scene_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("scene", help="scene file (YAML/JSON) or RotorPy world (JSON)")
    p.add_argument("--start", metavar="X,Y[,Z]", help="start position (required for RotorPy worlds), "
                   "e.g. --start -1,2,1")
    p.add_argument("--goal", metavar="X,Y[,Z]", help="goal position (required for RotorPy worlds)")
    p.add_argument("--clearance", type=float, help="override the clearance, metres (RotorPy worlds: 0.3)")


def scene_from_args(args: argparse.Namespace) -> Scene:
    start = parse_vector(args.start, "--start") if args.start else None
    goal = parse_vector(args.goal, "--goal") if args.goal else None
    return load_scene(args.scene, start=start, goal=goal, clearance=args.clearance)


def _flush_c_stdio() -> None:
    with contextlib.suppress(Exception):       # no C library to flush: nothing buffered there either
        ctypes.CDLL(None).fflush(None)


@contextlib.contextmanager
def stdout_to_stderr() -> Iterator[None]:
    """Send everything written to stdout, by Python or by a native backend (HiGHS's banner, IPOPT's), to stderr
    while the block runs, so that stdout carries only the command's own result (e.g. ``--json``).

    File descriptor 1 is pointed at descriptor 2 and restored afterwards, C stdio buffers flushed on both sides.
    """
    sys.stdout.flush()
    _flush_c_stdio()
    try:
        saved = os.dup(1)
    except OSError:                             # no stdout descriptor at all: nothing to keep clean
        yield
        return
    try:
        os.dup2(2, 1)
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stdout.flush()
        _flush_c_stdio()
        os.dup2(saved, 1)
        os.close(saved)


def add_planner_argument(p: argparse.ArgumentParser, help: str) -> None:
    """``--planner``: a name of :func:`optplan.planners.planner_names` (the registry's methods and ``auto``), in any
    case."""
    from optplan.planners.registry import AUTO, canonical_planner, planner_names

    p.add_argument("--planner", default=AUTO, choices=planner_names(), type=canonical_planner, help=help)
