"""Comparison suites as data: a YAML file lists the scenes and the matrix of methods to run on each.

A suite file::

    name: standard
    time_budget_s: 120          # per cell, seconds (a cell over budget is killed and recorded as "timeout")
    scenes:
      - file: ../../scenes/paper-2d.yaml                   # paths relative to the suite file
      - rotorpy: ../../scenes/rotorpy/pillar.json          # a RotorPy world with its endpoints
        start: [-3, 0, 1]
        goal: [2, 0, 1.5]
        clearance: 0.3
      - family: forest                                     # generated: comparisons.generators.FAMILIES
        dimension: 3
        seeds: [1, 2, 3]
        options: {pillars: 14}
      - scene: {name: tiny, dimension: 2, ...}             # inline, in the scene-file format
    matrix:                     # optplan pipelines: planners x smoother solvers x points x QP solvers
      planners: [sz, mip]       # or auto, search; sz-paper, mip-paper: the paper's methods as published
      smoother_solvers: [ipopt] # "none" skips smoothing
      points: [100]
      qp_solvers: [OSQP]        # "none" skips minimum snap (path only)
      fly: false                # also fly each trajectory in the RotorPy simulator
    peers:                      # optional; rows are skipped with a note when a peer is not installed
      planners: [RRTConnect, RRTstar]                      # OMPL, with path simplification (or BITstar)
      trajectories: [rotorpy-minsnap, minsnap-trajectories] # fed the waypoints of optplan's first pipeline
      time_s: 1.0               # OMPL planning time per query, seconds
    methods:                    # optional user methods: a callable "module:function"(scene, options) -> dict
      - {label: my-planner, callable: "mypkg.bench:run", options: {}}

Every generated or inline scene is validated through :func:`apf.scene_from_dict`; a bad suite raises
:class:`optplan.InputError` naming the file, the key and the value. Inputs are bounded so that no suite hangs the
loader or the run: generator options (:data:`OPTION_LIMITS`), seeds per entry, scenes, methods, cells, smoothed
points, budgets, and the size of the file itself (:data:`LIMITS`).
"""

from __future__ import annotations

import collections
import itertools
import math
import os
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypedDict

import yaml

from apf import SceneError, load_scene, scene_from_dict
from comparisons.generators import FAMILIES, generate, option_defaults
from optplan.errors import InputError
from optplan.planners.registry import planner_names
from optplan.planners.settings import MIPSettings, SZSettings

__all__ = ["Method", "Suite", "load_suite", "PAPER_METHODS", "PEER_PLANNERS", "PEER_TRAJECTORIES", "LIMITS",
           "OPTION_LIMITS"]

PAPER_METHODS: dict[str, tuple[str, SZSettings | MIPSettings]] = {
    "sz-paper": ("sz", SZSettings(follow_boundary=False)),
    "mip-paper": ("mip", MIPSettings(normal_moves=False, line_search_steps=1, shortcut=False)),
}
"""The paper's methods as published (name -> its planner and settings), by the name a suite's ``matrix.planners``
gives them: the safe-zone walk without boundary following, the moving points without normal moves, line search or
shortcuts, and neither path shortened (``PlanSettings.shorten = None``); smoothed and timed like the others."""

PEER_PLANNERS = ("RRTConnect", "RRTstar", "BITstar")
PEER_TRAJECTORIES = ("rotorpy-minsnap", "minsnap-trajectories")

_TOP = {"name", "description", "time_budget_s", "scenes", "matrix", "peers", "methods"}
_MATRIX = {"planners", "smoother_solvers", "points", "qp_solvers", "fly"}
_PEERS = {"planners", "trajectories", "time_s"}
_SCENE_KINDS = ("file", "rotorpy", "family", "scene")


class _Limits(TypedDict):
    """The keys of :data:`LIMITS`."""

    file_bytes: int
    seeds: int
    scenes: int
    methods: int
    cells: int
    points: int
    time_budget_s: float
    peer_time_s: float
    name_chars: int


LIMITS: _Limits = {"file_bytes": 5_000_000, "seeds": 1000, "scenes": 2000, "methods": 500, "cells": 100_000,
                   "points": 5000, "time_budget_s": 86_400.0, "peer_time_s": 3600.0, "name_chars": 200}
"""Caps on a suite: file size, seeds per family entry, scenes, methods, cells (scenes x methods), smoothed points,
the per-cell budget and the OMPL time (seconds), the length of a name."""

OPTION_LIMITS: dict[str, tuple[type, float, float]] = {
    "pillars": (int, 0, 200), "boxes": (int, 0, 2000), "rows": (int, 1, 30), "cols": (int, 1, 30),
    "size": (float, 1.0, 1000.0), "height": (float, 0.5, 100.0), "cell": (float, 0.1, 50.0),
    "width": (float, 0.01, 50.0), "wall": (float, 0.01, 50.0), "depth": (float, 0.1, 100.0),
    "mouth": (float, 0.1, 100.0), "opening": (float, 0.1, 100.0), "side": (float, 0.01, 100.0),
    "clearance": (float, 0.01, 10.0), "gamma": (float, 0.01, 1000.0), "street": (float, 0.5, 100.0),
    "alley": (float, 0.1, 50.0), "tall": (float, 0.0, 1.0), "overhang": (float, 0.1, 100.0),
    "shelf": (float, 0.1, 100.0),
}
"""``(type, lowest, highest)`` of each generator option (a sequence option bounds each element). An option not
listed here is bounded by its default's type: whole numbers 0 to 1000, numbers -10000 to 10000."""

_OTHER_INT = (int, 0, 1000)
_OTHER_FLOAT = (float, -1e4, 1e4)


@dataclass(frozen=True)
class Method:
    """One column of the matrix: how a cell turns a scene into a row.

    Attributes
    ----------
    kind : str
        ``"optplan"`` (the pipeline), ``"ompl"`` (peer path planner), ``"trajectory-peer"`` (peer trajectory
        generator fed optplan's waypoints) or ``"callable"`` (a user method).
    label : str
        The method's name in the report (unique in a suite).
    options : tuple of (str, object)
        Kind-specific settings (planner, smoother solver, points, QP solver, fly, peer name, ...), sorted by key.
    """

    kind: str
    label: str
    options: tuple[tuple[str, Any], ...] = ()

    def get(self, key: str, default: Any = None) -> Any:
        return dict(self.options).get(key, default)


@dataclass(frozen=True)
class Suite:
    """A loaded, validated suite.

    Attributes
    ----------
    name : str
    source : str
        The suite file.
    time_budget_s : float
        Wall-time budget of one cell, seconds.
    scenes : tuple of (str, dict, dict)
        ``(name, scene mapping, provenance)`` per scene, in file order; provenance holds ``family``, ``seed``.
    methods : tuple of Method
    """

    name: str
    source: str
    time_budget_s: float
    scenes: tuple[tuple[str, dict, dict], ...]
    methods: tuple[Method, ...]
    description: str = ""
    extra: dict = field(default_factory=dict, compare=False)


def _list(value: Any, source: str, key: str, allowed: tuple | None = None, kind: type | None = None) -> list:
    if value is None:
        return []
    if not isinstance(value, list):
        value = [value]
    for v in value:
        if kind is not None and (not isinstance(v, kind) or isinstance(v, bool)):
            raise InputError(source, key, v, f"expected {kind.__name__} values")
        if allowed is not None and v not in allowed:
            raise InputError(source, key, v, f"unknown value (allowed: {', '.join(map(str, allowed))})")
    return value


def _unknown(data: Mapping, allowed: set, source: str, where: str) -> None:
    extra = sorted(set(data) - allowed, key=str)
    if extra:
        raise InputError(source, f"{where}{extra[0]}", data[extra[0]],
                         f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _number(value: Any, kind: type) -> bool:
    if isinstance(value, bool) or not isinstance(value, int | float):
        return False
    return isinstance(value, int) if kind is int else math.isfinite(value)


def _check_options(family: str, options: Mapping, source: str, key: str) -> None:
    """Refuse an unknown generator option, or one of the wrong type or outside :data:`OPTION_LIMITS`."""
    params = option_defaults(family)
    for name, value in options.items():
        where = f"{key}.options.{name}"
        if name not in params:
            raise InputError(source, where, value,
                             f"not an option of {family} (options: {', '.join(sorted(params))})")
        default = params[name]
        sequence = isinstance(default, tuple | list)
        example = default[0] if sequence and default else default
        kind, lo, hi = OPTION_LIMITS.get(name, _OTHER_INT if isinstance(example, int) else _OTHER_FLOAT)
        what = "whole number" if kind is int else "number"
        if sequence:
            if not isinstance(value, list) or len(value) != len(default):
                raise InputError(source, where, value, f"expected a list of {len(default)} {what}s")
            items = value
        else:
            items = [value]
        for v in items:
            if not _number(v, kind):
                raise InputError(source, where, value, f"expected a {what}")
            if not lo <= v <= hi:
                raise InputError(source, where, value, f"must be between {lo:g} and {hi:g}")


def _file_scene(entry: Mapping, base: Path, source: str, key: str) -> list[tuple[str, dict, dict]]:
    """The scene of a ``file:`` entry (a scene file, relative to the suite file), renamed by its ``name``."""
    _unknown(entry, {"file", "name"}, source, f"{key}.")
    scene = load_scene(base / str(entry["file"]))
    data = scene.to_dict()
    if "name" in entry:
        data["name"] = str(entry["name"])
    return [(data["name"], data, {"family": "file", "seed": ""})]


def _rotorpy_scene(entry: Mapping, base: Path, source: str, key: str) -> list[tuple[str, dict, dict]]:
    """The scene of a ``rotorpy:`` entry: a RotorPy world with the entry's start, goal and clearance."""
    _unknown(entry, {"rotorpy", "start", "goal", "clearance", "name"}, source, f"{key}.")
    for k in ("start", "goal"):
        if k not in entry:
            raise InputError(source, f"{key}.{k}", None, "a RotorPy world needs start and goal")
    path = base / str(entry["rotorpy"])
    scene = load_scene(path, start=entry["start"], goal=entry["goal"], clearance=entry.get("clearance", 0.3))
    data = scene.to_dict()
    data["name"] = str(entry.get("name", f"rotorpy-{path.stem}"))
    return [(data["name"], data, {"family": "rotorpy", "seed": ""})]


def _seeds(entry: Mapping, source: str, key: str) -> list:
    """The seeds of a ``family:`` entry (``[0]`` when it gives none), each checked, at most :data:`LIMITS` of them."""
    seeds = _list(entry.get("seeds", [0]), source, f"{key}.seeds", kind=int)
    if len(seeds) > LIMITS["seeds"]:
        raise InputError(source, f"{key}.seeds", len(seeds), f"at most {LIMITS['seeds']} seeds an entry")
    for seed in seeds:
        if not 0 <= seed < 2 ** 63:
            raise InputError(source, f"{key}.seeds", seed, "a seed is a whole number from 0 to 2**63-1")
    return seeds


def _family_scenes(entry: Mapping, base: Path, source: str, key: str) -> list[tuple[str, dict, dict]]:
    """The scenes of a ``family:`` entry: one generated scene per seed, each validated (``base`` is unused)."""
    _unknown(entry, {"family", "dimension", "seeds", "options"}, source, f"{key}.")
    family = entry["family"]
    if family not in FAMILIES:
        raise InputError(source, f"{key}.family", family, f"unknown family (allowed: {', '.join(FAMILIES)})")
    dim = entry.get("dimension", 3)
    if dim not in (2, 3):
        raise InputError(source, f"{key}.dimension", dim, "expected 2 or 3")
    seeds = _seeds(entry, source, key)
    options = entry.get("options", {}) or {}
    if not isinstance(options, Mapping):
        raise InputError(source, f"{key}.options", options, "expected a mapping")
    _check_options(family, options, source, key)
    out: list[tuple[str, dict, dict]] = []
    for seed in seeds:
        try:
            data = generate(family, dim, seed, **options)
        except (ValueError, ArithmeticError, IndexError) as e:
            raise InputError(source, f"{key}.options", dict(options),
                             f"{family} cannot make a scene with these options ({e})") from e
        scene_from_dict(data, source=f"{source}: {key} ({family} seed {seed})")
        out.append((data["name"], data, {"family": family, "seed": seed}))
    return out


def _inline_scene(entry: Mapping, base: Path, source: str, key: str) -> list[tuple[str, dict, dict]]:
    """The scene of a ``scene:`` entry (a scene mapping in the suite file), validated (``base`` is unused)."""
    data = entry["scene"]
    if not isinstance(data, Mapping) or "name" not in data:
        raise InputError(source, f"{key}.scene", data, "expected a scene mapping with a name")
    scene_from_dict(data, source=f"{source}: {key}")
    return [(str(data["name"]), scene_from_dict(data, source=source).to_dict(), {"family": "inline", "seed": ""})]


_SCENE_LOADERS = {"file": _file_scene, "rotorpy": _rotorpy_scene, "family": _family_scenes, "scene": _inline_scene}
"""The ``(name, scene mapping, provenance)`` list of one scene entry, by its kind (:data:`_SCENE_KINDS`)."""


def _entry_scenes(entry: Any, base: Path, source: str, key: str) -> list[tuple[str, dict, dict]]:
    """The scenes of one entry of ``scenes`` (at ``key``): its kind's loader, with any failure of the scene loader
    or the generator turned into an :class:`InputError` naming the entry."""
    if not isinstance(entry, Mapping):
        raise InputError(source, key, entry, "expected a mapping with one of: " + ", ".join(_SCENE_KINDS))
    kinds = [k for k in _SCENE_KINDS if k in entry]
    if len(kinds) != 1:
        raise InputError(source, key, dict(entry), "give exactly one of: " + ", ".join(_SCENE_KINDS))
    try:
        return _SCENE_LOADERS[kinds[0]](entry, base, source, key)
    except InputError:
        raise
    except SceneError as e:
        raise InputError(source, key, dict(entry), f"the scene is not valid: {e}") from e
    except UnicodeDecodeError as e:
        raise InputError(source, key, dict(entry), "the scene file is not UTF-8 text (is it a scene file?)") from e
    except (OSError, ValueError, TypeError, KeyError, AttributeError, IndexError, RecursionError) as e:
        # a garbage scene file or mapping that the scene loader did not turn into a SceneError
        raise InputError(source, key, dict(entry), f"the scene is not valid: {type(e).__name__}: {e}") from e


def _scenes(entries: Any, base: Path, source: str) -> list[tuple[str, dict, dict]]:
    """The ``(name, scene mapping, provenance)`` of every scene of the ``scenes`` list, in file order (names unique,
    at most :data:`LIMITS` of them)."""
    if not isinstance(entries, list) or not entries:
        raise InputError(source, "scenes", entries, "expected a non-empty list of scene entries")
    out: list[tuple[str, dict, dict]] = []
    for i, entry in enumerate(entries):
        out += _entry_scenes(entry, base, source, f"scenes[{i}]")
        if len(out) > LIMITS["scenes"]:
            raise InputError(source, "scenes", f"{len(out)}+", f"at most {LIMITS['scenes']} scenes in a suite")
    names = [n for n, _, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(source, "scenes", dup[0], "scene names must be unique in a suite")
    return out


def _matrix_methods(matrix: Any, source: str) -> list[Method]:
    """The optplan pipelines of ``matrix``: planners x smoother solvers x points x QP solvers."""
    if not isinstance(matrix, Mapping):
        raise InputError(source, "matrix", matrix, "expected a mapping")
    _unknown(matrix, _MATRIX, source, "matrix.")
    planners = _list(matrix.get("planners", ["auto"]), source, "matrix.planners", (*planner_names(), *PAPER_METHODS))
    solvers = _list(matrix.get("smoother_solvers", ["ipopt"]), source, "matrix.smoother_solvers", kind=str)
    points = _list(matrix.get("points", [100]), source, "matrix.points", kind=int)
    qps = _list(matrix.get("qp_solvers", ["OSQP"]), source, "matrix.qp_solvers", kind=str)
    fly = matrix.get("fly", False)
    if not isinstance(fly, bool):
        raise InputError(source, "matrix.fly", fly, "expected true or false")
    for n in points:
        if not 3 <= n <= LIMITS["points"]:
            raise InputError(source, "matrix.points", n, f"must be from 3 to {LIMITS['points']}")
    methods: list[Method] = []
    for planner, solver, n, qp in itertools.product(planners, solvers, points, qps):
        smooth = solver != "none"
        parts = [planner] + ([f"{solver}/{n}"] if smooth else []) + ([qp] if qp != "none" else [])
        label = "optplan " + "+".join(parts)
        opts = {"planner": planner, "smoother_solver": solver if smooth else "", "points": n if smooth else 0,
                "qp_solver": qp if qp != "none" else "", "fly": fly}
        methods.append(Method("optplan", label, tuple(sorted(opts.items()))))
    return methods


def _peer_methods(peers: Any, optplan: list[Method], source: str) -> list[Method]:
    """The peers of ``peers``: OMPL planners, then trajectory generators fed the waypoints of the first of the
    ``optplan`` pipelines."""
    if not isinstance(peers, Mapping):
        raise InputError(source, "peers", peers, "expected a mapping")
    _unknown(peers, _PEERS, source, "peers.")
    time_s = peers.get("time_s", 1.0)
    if not _number(time_s, float) or not 0 < time_s <= LIMITS["peer_time_s"]:
        raise InputError(source, "peers.time_s", time_s,
                         f"expected a number of seconds > 0 and at most {LIMITS['peer_time_s']:g}")
    methods = [Method("ompl", f"ompl {p}", (("planner", p), ("time_s", float(time_s))))
               for p in _list(peers.get("planners"), source, "peers.planners", PEER_PLANNERS)]
    ref = next((m for m in optplan if m.kind == "optplan"), None)
    trajs = _list(peers.get("trajectories"), source, "peers.trajectories", PEER_TRAJECTORIES)
    if trajs and ref is None:
        raise InputError(source, "peers.trajectories", trajs,
                         "trajectory peers are fed optplan's waypoints: give a matrix with at least one planner")
    for t in trajs:
        opts = dict(ref.options) if ref else {}
        opts.update(peer=t, reference=ref.label if ref else "")
        methods.append(Method("trajectory-peer", t, tuple(sorted(opts.items()))))
    return methods


def _callable_methods(entries: Any, source: str) -> list[Method]:
    """The user methods of ``methods``: ``{label, callable: "module:function", options}`` each."""
    methods: list[Method] = []
    for i, m in enumerate(entries or []):
        key = f"methods[{i}]"
        if not isinstance(m, Mapping) or "callable" not in m or "label" not in m:
            raise InputError(source, key, m, "expected {label: ..., callable: 'module:function', options: {...}}")
        _unknown(m, {"label", "callable", "options"}, source, f"{key}.")
        if ":" not in str(m["callable"]):
            raise InputError(source, f"{key}.callable", m["callable"], "expected 'module:function'")
        opts = dict(m.get("options") or {})
        opts["callable"] = str(m["callable"])
        methods.append(Method("callable", str(m["label"]), tuple(sorted(opts.items()))))
    return methods


def _methods(data: Mapping, source: str) -> list[Method]:
    """Every method of a suite: the matrix's pipelines, the peers, the user methods (labels unique, at most
    :data:`LIMITS` of them)."""
    methods: list[Method] = []
    matrix = data.get("matrix")
    if matrix is not None:
        methods += _matrix_methods(matrix, source)
    peers = data.get("peers")
    if peers is not None:
        methods += _peer_methods(peers, methods, source)
    methods += _callable_methods(data.get("methods"), source)
    if not methods:
        raise InputError(source, "matrix", None, "the suite runs no method: give a matrix, peers or methods")
    if len(methods) > LIMITS["methods"]:
        raise InputError(source, "methods", len(methods), f"at most {LIMITS['methods']} methods in a suite")
    labels = [m.label for m in methods]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise InputError(source, "methods", dup[0], "method labels must be unique")
    return methods


def load_suite(path: str | os.PathLike[str]) -> Suite:
    """Load and validate a suite file (YAML).

    Raises
    ------
    InputError
        When the file cannot be read or parsed, or a key or value is wrong (the message names file, key, value).
    """
    path = Path(path)
    source = str(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(LIMITS["file_bytes"] + 1)
    except OSError as e:
        raise InputError(source, "<file>", str(path), f"cannot be read ({e.strerror or e})") from e
    if len(raw) > LIMITS["file_bytes"]:
        raise InputError(source, "<file>", str(path), f"is larger than {LIMITS['file_bytes']} bytes: not a suite")
    try:
        data = yaml.safe_load(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as e:
        raise InputError(source, "<file>", str(path), f"is not UTF-8 text: byte {e.start} is "
                         f"0x{raw[e.start]:02x} (binary, UTF-16 or Latin-1?): a suite is YAML, save it as UTF-8") from e
    except yaml.YAMLError as e:
        raise InputError(source, "<file>", str(path), f"is not valid YAML: {e}") from e
    except RecursionError as e:
        raise InputError(source, "<file>", str(path), "is nested too deeply to be a suite") from e
    if not isinstance(data, Mapping):
        raise InputError(source, "<top level>", type(data).__name__, "a suite file must hold a mapping")
    _unknown(data, _TOP, source, "")
    name = data.get("name", path.stem)
    if isinstance(name, int | float) and not isinstance(name, bool):
        name = str(name)   # name: 2024
    if not isinstance(name, str) or not name.strip() or len(name) > LIMITS["name_chars"]:
        raise InputError(source, "name", name, f"expected a non-empty string of at most {LIMITS['name_chars']} "
                         "characters")
    budget = data.get("time_budget_s", 120.0)
    if not _number(budget, float) or not 0 < budget <= LIMITS["time_budget_s"]:
        raise InputError(source, "time_budget_s", budget,
                         f"expected a number of seconds > 0 and at most {LIMITS['time_budget_s']:g}")
    scenes = _scenes(data.get("scenes"), path.parent, source)
    methods = _methods(data, source)
    if len(scenes) * len(methods) > LIMITS["cells"]:
        raise InputError(source, "scenes", len(scenes), f"{len(scenes)} scenes x {len(methods)} methods is more "
                         f"than {LIMITS['cells']} cells: split the suite")
    ids = collections.Counter(f"{n}|{m.label}" for n, _, _ in scenes for m in methods)
    dup = next((i for i, k in ids.items() if k > 1), None)
    if dup is not None:   # "a|b" x "c" and "a" x "b|c"
        raise InputError(source, "methods", dup, "two scene and method pairs give the same cell id: rename one "
                         "(avoid '|' in scene names and method labels)")
    return Suite(name=name, source=source, time_budget_s=float(budget),
                 scenes=tuple(scenes), methods=tuple(methods), description=str(data.get("description", "")))
