"""No import cycle (issue 17): every module of apf, optplan and comparisons imports alone in a fresh interpreter, so
no module works only because another one happened to be imported first."""

from __future__ import annotations

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = ("apf", "optplan", "comparisons")


def _modules() -> list[str]:
    names = []
    for path in sorted(p for pkg in PACKAGES for p in (ROOT / pkg).rglob("*.py")):
        parts = path.relative_to(ROOT).with_suffix("").parts
        if parts[-1] == "__main__":          # runs the command line
            continue
        names.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return names


def _import_alone(name: str) -> tuple[str, int, str]:
    out = subprocess.run([sys.executable, "-c", f"import {name}"], cwd=ROOT, capture_output=True, text=True,
                         timeout=300)
    return name, out.returncode, out.stderr.strip().splitlines()[-1] if out.returncode else ""


def test_every_module_imports_alone_in_a_fresh_interpreter():
    names = _modules()
    assert len(names) > 90 and "optplan.pipeline" in names and "comparisons.cells" in names
    with ThreadPoolExecutor(max_workers=2) as pool:
        failed = [r for r in pool.map(_import_alone, names) if r[1] != 0]
    assert not failed, failed
