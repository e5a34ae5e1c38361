"""The warm end-to-end benchmark's rows and summary (comparisons/bench_plan.py) on two of its scenes (no timing
checks)."""

from __future__ import annotations

import pytest

from comparisons import bench_plan


def test_the_scenes_are_the_standard_suite_and_the_shipped_box_scenes():
    names = [name for name, _ in bench_plan.scenes()]
    assert len(names) == len(set(names)) and len(names) >= 34
    assert set(bench_plan.SHIPPED) <= set(names)


def test_a_row_holds_every_stage_and_the_plan_it_timed(monkeypatch):
    two = [s for s in bench_plan.scenes() if s[0] in ("paper-2d", "trap-2d")]
    monkeypatch.setattr(bench_plan, "scenes", lambda: two)
    rows = bench_plan.run(repeats=1)
    assert [r["scene"] for r in rows] == ["paper-2d", "trap-2d"]
    for r in rows:
        assert r["success"] and r["length_m"] > 8 and r["duration_s"] > 3
        stages = sum(r[f"{k}_ms"] for k in bench_plan.STAGES)
        assert 0 < stages <= r["total_ms"] * (1 + 1e-6)
    text = bench_plan.summary(rows)
    assert text.startswith("Median over 2 scenes (2 succeeded)") and "minimum snap" in text
    with pytest.raises(ValueError):
        bench_plan.summary([])
