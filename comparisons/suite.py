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
      - family: forest                                     # generated: forest, maze, u_trap, window
        dimension: 3
        seeds: [1, 2, 3]
        options: {pillars: 14}
      - scene: {name: tiny, dimension: 2, ...}             # inline, in the scene-file format
    matrix:                     # optplan pipelines: planners x smoother solvers x points x QP solvers
      planners: [sz, mip]
      smoother_solvers: [ipopt] # "none" skips smoothing
      points: [100]
      qp_solvers: [OSQP]        # "none" skips minimum snap (path only)
      fly: false                # also fly each trajectory in the RotorPy simulator
    peers:                      # optional; rows are skipped with a note when a peer is not installed
      planners: [RRTConnect, RRTstar]                      # OMPL, with path simplification
      trajectories: [rotorpy-minsnap, minsnap-trajectories] # fed the waypoints of optplan's first pipeline
      time_s: 1.0               # OMPL planning time per query, seconds
    methods:                    # optional user methods: a callable "module:function"(scene, options) -> dict
      - {label: my-planner, callable: "mypkg.bench:run", options: {}}

Every generated or inline scene is validated through :func:`apf.scene_from_dict`; a bad suite raises
:class:`optplan.InputError` naming the file, the key and the value.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from apf import SceneError, load_scene, scene_from_dict
from comparisons.generators import FAMILIES, generate
from optplan.errors import InputError

__all__ = ["Method", "Suite", "load_suite", "OPTPLAN_PLANNERS", "PEER_PLANNERS", "PEER_TRAJECTORIES"]

OPTPLAN_PLANNERS = ("auto", "sz", "mip", "search")
PEER_PLANNERS = ("RRTConnect", "RRTstar")
PEER_TRAJECTORIES = ("rotorpy-minsnap", "minsnap-trajectories")

_TOP = {"name", "description", "time_budget_s", "scenes", "matrix", "peers", "methods"}
_MATRIX = {"planners", "smoother_solvers", "points", "qp_solvers", "fly"}
_PEERS = {"planners", "trajectories", "time_s"}
_SCENE_KINDS = ("file", "rotorpy", "family", "scene")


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
    extra = sorted(set(data) - allowed)
    if extra:
        raise InputError(source, f"{where}{extra[0]}", data[extra[0]],
                         f"unknown key (allowed: {', '.join(sorted(allowed))})")


def _scenes(entries: Any, base: Path, source: str) -> list[tuple[str, dict, dict]]:
    if not isinstance(entries, list) or not entries:
        raise InputError(source, "scenes", entries, "expected a non-empty list of scene entries")
    out: list[tuple[str, dict, dict]] = []
    for i, entry in enumerate(entries):
        key = f"scenes[{i}]"
        if not isinstance(entry, Mapping):
            raise InputError(source, key, entry, "expected a mapping with one of: " + ", ".join(_SCENE_KINDS))
        kinds = [k for k in _SCENE_KINDS if k in entry]
        if len(kinds) != 1:
            raise InputError(source, key, dict(entry), "give exactly one of: " + ", ".join(_SCENE_KINDS))
        kind = kinds[0]
        try:
            if kind == "file":
                _unknown(entry, {"file", "name"}, source, f"{key}.")
                scene = load_scene(base / str(entry["file"]))
                data = scene.to_dict()
                if "name" in entry:
                    data["name"] = str(entry["name"])
                out.append((data["name"], data, {"family": "file", "seed": ""}))
            elif kind == "rotorpy":
                _unknown(entry, {"rotorpy", "start", "goal", "clearance", "name"}, source, f"{key}.")
                for k in ("start", "goal"):
                    if k not in entry:
                        raise InputError(source, f"{key}.{k}", None, "a RotorPy world needs start and goal")
                path = base / str(entry["rotorpy"])
                scene = load_scene(path, start=entry["start"], goal=entry["goal"],
                                   clearance=entry.get("clearance", 0.3))
                data = scene.to_dict()
                data["name"] = str(entry.get("name", f"rotorpy-{path.stem}"))
                out.append((data["name"], data, {"family": "rotorpy", "seed": ""}))
            elif kind == "family":
                _unknown(entry, {"family", "dimension", "seeds", "options"}, source, f"{key}.")
                family = entry["family"]
                if family not in FAMILIES:
                    raise InputError(source, f"{key}.family", family,
                                     f"unknown family (allowed: {', '.join(FAMILIES)})")
                dim = entry.get("dimension", 3)
                if dim not in (2, 3):
                    raise InputError(source, f"{key}.dimension", dim, "expected 2 or 3")
                seeds = _list(entry.get("seeds", [0]), source, f"{key}.seeds", kind=int)
                options = entry.get("options", {}) or {}
                if not isinstance(options, Mapping):
                    raise InputError(source, f"{key}.options", options, "expected a mapping")
                for seed in seeds:
                    try:
                        data = generate(family, dim, seed, **options)
                    except TypeError as e:
                        raise InputError(source, f"{key}.options", dict(options), f"not an option of {family}: {e}") \
                            from e
                    scene_from_dict(data, source=f"{source}: {key} ({family} seed {seed})")
                    out.append((data["name"], data, {"family": family, "seed": seed}))
            else:
                data = entry["scene"]
                if not isinstance(data, Mapping) or "name" not in data:
                    raise InputError(source, f"{key}.scene", data, "expected a scene mapping with a name")
                scene_from_dict(data, source=f"{source}: {key}")
                out.append((str(data["name"]), scene_from_dict(data, source=source).to_dict(),
                            {"family": "inline", "seed": ""}))
        except SceneError as e:
            raise InputError(source, key, dict(entry), f"the scene is not valid: {e}") from e
    names = [n for n, _, _ in out]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(source, "scenes", dup[0], "scene names must be unique in a suite")
    return out


def _methods(data: Mapping, source: str) -> list[Method]:
    methods: list[Method] = []
    matrix = data.get("matrix")
    if matrix is not None:
        if not isinstance(matrix, Mapping):
            raise InputError(source, "matrix", matrix, "expected a mapping")
        _unknown(matrix, _MATRIX, source, "matrix.")
        planners = _list(matrix.get("planners", ["auto"]), source, "matrix.planners", OPTPLAN_PLANNERS)
        solvers = _list(matrix.get("smoother_solvers", ["ipopt"]), source, "matrix.smoother_solvers", kind=str)
        points = _list(matrix.get("points", [100]), source, "matrix.points", kind=int)
        qps = _list(matrix.get("qp_solvers", ["OSQP"]), source, "matrix.qp_solvers", kind=str)
        fly = matrix.get("fly", False)
        if not isinstance(fly, bool):
            raise InputError(source, "matrix.fly", fly, "expected true or false")
        for n in points:
            if n < 3:
                raise InputError(source, "matrix.points", n, "must be at least 3")
        for planner, solver, n, qp in itertools.product(planners, solvers, points, qps):
            smooth = solver != "none"
            parts = [planner] + ([f"{solver}/{n}"] if smooth else []) + ([qp] if qp != "none" else [])
            label = "optplan " + "+".join(parts)
            opts = {"planner": planner, "smoother_solver": solver if smooth else "", "points": n if smooth else 0,
                    "qp_solver": qp if qp != "none" else "", "fly": fly}
            methods.append(Method("optplan", label, tuple(sorted(opts.items()))))
    peers = data.get("peers")
    if peers is not None:
        if not isinstance(peers, Mapping):
            raise InputError(source, "peers", peers, "expected a mapping")
        _unknown(peers, _PEERS, source, "peers.")
        time_s = peers.get("time_s", 1.0)
        if isinstance(time_s, bool) or not isinstance(time_s, int | float) or time_s <= 0:
            raise InputError(source, "peers.time_s", time_s, "expected a number of seconds > 0")
        for p in _list(peers.get("planners"), source, "peers.planners", PEER_PLANNERS):
            methods.append(Method("ompl", f"ompl {p}", (("planner", p), ("time_s", float(time_s)))))
        ref = next((m for m in methods if m.kind == "optplan"), None)
        trajs = _list(peers.get("trajectories"), source, "peers.trajectories", PEER_TRAJECTORIES)
        if trajs and ref is None:
            raise InputError(source, "peers.trajectories", trajs,
                             "trajectory peers are fed optplan's waypoints: give a matrix with at least one planner")
        for t in trajs:
            opts = dict(ref.options) if ref else {}
            opts.update(peer=t, reference=ref.label if ref else "")
            methods.append(Method("trajectory-peer", t, tuple(sorted(opts.items()))))
    for i, m in enumerate(data.get("methods") or []):
        key = f"methods[{i}]"
        if not isinstance(m, Mapping) or "callable" not in m or "label" not in m:
            raise InputError(source, key, m, "expected {label: ..., callable: 'module:function', options: {...}}")
        _unknown(m, {"label", "callable", "options"}, source, f"{key}.")
        if ":" not in str(m["callable"]):
            raise InputError(source, f"{key}.callable", m["callable"], "expected 'module:function'")
        opts = dict(m.get("options") or {})
        opts["callable"] = str(m["callable"])
        methods.append(Method("callable", str(m["label"]), tuple(sorted(opts.items()))))
    if not methods:
        raise InputError(source, "matrix", None, "the suite runs no method: give a matrix, peers or methods")
    labels = [m.label for m in methods]
    dup = sorted({x for x in labels if labels.count(x) > 1})
    if dup:
        raise InputError(source, "methods", dup[0], "method labels must be unique")
    return methods


def load_suite(path: str | Path) -> Suite:
    """Load and validate a suite file (YAML).

    Raises
    ------
    InputError
        When the file cannot be read or parsed, or a key or value is wrong (the message names file, key, value).
    """
    path = Path(path)
    source = str(path)
    try:
        data = yaml.safe_load(path.read_text())
    except OSError as e:
        raise InputError(source, "<file>", str(path), f"cannot be read ({e.strerror or e})") from e
    except yaml.YAMLError as e:
        raise InputError(source, "<file>", str(path), f"is not valid YAML: {e}") from e
    if not isinstance(data, Mapping):
        raise InputError(source, "<top level>", type(data).__name__, "a suite file must hold a mapping")
    _unknown(data, _TOP, source, "")
    budget = data.get("time_budget_s", 120.0)
    if isinstance(budget, bool) or not isinstance(budget, int | float) or not budget > 0:
        raise InputError(source, "time_budget_s", budget, "expected a number of seconds > 0")
    scenes = _scenes(data.get("scenes"), path.parent, source)
    methods = _methods(data, source)
    return Suite(name=str(data.get("name", path.stem)), source=source, time_budget_s=float(budget),
                 scenes=tuple(scenes), methods=tuple(methods), description=str(data.get("description", "")))
