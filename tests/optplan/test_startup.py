"""Start-up (issue 16): the command line and the packages import no numerical backend until a stage needs it, and
the packages' lazy names resolve as eager imports did. Behaviour only; the times are in
``comparisons/bench_startup.py``."""

from __future__ import annotations

import importlib
import json
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
HEAVY = ("cvxpy", "casadi", "matplotlib", "scipy", "pymavlink", "rotorpy", "osqp", "clarabel")
PACKAGES = ("apf", "optplan", "optplan.setpoints", "optplan.minsnap", "optplan.smoother", "optplan.planners",
            "optplan.fly")


def heavy_after(code: str) -> list[str]:
    """The heavy modules a fresh interpreter has imported after running ``code``."""
    probe = f"{code}\nimport json, sys\nprint(json.dumps(sorted(m for m in {HEAVY!r} if m in sys.modules)))"
    out = subprocess.run([sys.executable, "-c", probe], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_cli_loads_no_backend():
    assert heavy_after("import optplan.cli") == []


def test_help_loads_no_backend():
    code = ("import contextlib, io\nfrom optplan.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()), contextlib.suppress(SystemExit):\n"
            "    main(['--help'])")
    assert heavy_after(code) == []


def test_every_sub_command_registers_without_a_backend():
    assert heavy_after("from optplan.cli import build_parser\nbuild_parser()") == []


@pytest.mark.parametrize("package", ("optplan", "apf", "optplan.setpoints", "optplan.smoother.settings",
                                     "optplan.planners.settings", "optplan.fly.settings"))
def test_packages_and_settings_load_no_backend(package):
    assert heavy_after(f"import {package}") == []


def test_check_needs_no_backend_but_casadi():
    code = ("import contextlib, io\nfrom optplan.cli import main\n"
            "with contextlib.redirect_stdout(io.StringIO()):\n"
            "    assert main(['check', 'scenes/paper-3d.yaml']) == 0")
    assert set(heavy_after(code)) <= {"casadi"}     # the safe zone's field; no solver, SciPy or plotting


def test_pipeline_names_resolve_as_before():
    import optplan
    from optplan import PlanSettings, plan
    from optplan.pipeline import PlanSettings as settings
    from optplan.pipeline import plan as pipeline_plan

    assert plan is pipeline_plan and optplan.plan is pipeline_plan and PlanSettings is settings


def test_scene_names_resolve_as_before():
    import apf
    from apf.scene import load_scene

    assert apf.load_scene is load_scene
    from apf import load_scene as lazy

    assert lazy is load_scene


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves_and_is_listed(package):
    module = importlib.import_module(package)
    for name in module.__all__:
        assert getattr(module, name) is not None, name
    assert set(module.__all__) <= set(dir(module))


@pytest.mark.parametrize("package", PACKAGES)
def test_unknown_name_is_an_attribute_error(package):
    module = importlib.import_module(package)
    with pytest.raises(AttributeError, match="no_such_name"):
        module.no_such_name  # noqa: B018
    assert not hasattr(module, "no_such_name")


def test_star_import_gives_every_public_name():
    names: dict[str, object] = {}
    exec("from optplan.setpoints import *", names)
    import optplan.setpoints

    assert set(optplan.setpoints.__all__) <= set(names)


def test_a_default_plan_imports_no_solver_it_does_not_use():
    """The default QP solver (active set) needs no cvxpy, OSQP or PIQP, and a plan without a flight no RotorPy:
    half a second of imports spared on every plan (Clarabel solves the yaw profile)."""
    import subprocess
    import sys

    code = ("import sys, apf; from optplan import plan; r = plan(apf.load_scene('scenes/paper-2d.yaml')); "
            "assert r.success; print(sorted({'cvxpy', 'osqp', 'piqp', 'rotorpy', 'clarabel'} & set(sys.modules)))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "['clarabel']", out.stderr[-500:]


def test_each_stages_settings_result_and_status_come_from_optplan():
    """``from optplan import MinsnapSettings`` and the like (issue 31): the same objects as in their stages."""
    import optplan
    from optplan.fly.settings import FlightSettings
    from optplan.minsnap.settings import MinsnapSettings
    from optplan.photogrammetry.status import SurveyStatus
    from optplan.planners.settings import SZSettings
    from optplan.smoother.result import SmootherStatus

    assert optplan.MinsnapSettings is MinsnapSettings and optplan.SZSettings is SZSettings
    assert optplan.FlightSettings is FlightSettings and optplan.SmootherStatus is SmootherStatus
    assert optplan.SurveyStatus is SurveyStatus
    stages = ("Plan", "Planner", "Smoother", "Minsnap", "Flight", "Survey")
    assert {f"{s}Status" for s in stages} | {f"{s}Result" for s in stages} <= set(optplan.__all__)
    assert heavy_after("from optplan import SmootherSettings, SZSettings, FlightSettings, YawSettings") == []


@pytest.mark.parametrize("package", PACKAGES)
def test_dir_lists_the_public_names_only(package):
    """``dir(optplan)`` shows what the package offers, not ``TYPE_CHECKING``, ``annotations`` or ``lazy_names``."""
    module = importlib.import_module(package)
    assert not {"TYPE_CHECKING", "annotations", "lazy_names"} & set(dir(module))
    assert set(module.__all__) <= set(dir(module))


def test_the_packages_are_marked_typed():
    """PEP 561: ``py.typed`` in apf and optplan, installed with them."""
    import apf
    import optplan

    for package in (apf, optplan):
        assert (Path(package.__file__).parent / "py.typed").is_file()
    text = (ROOT / "pyproject.toml").read_text()
    assert '"py.typed"' in text
