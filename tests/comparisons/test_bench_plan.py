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


def test_against_an_earlier_commit_keeps_each_sides_fastest_and_their_ratio(monkeypatch):
    """--against REV alternates the measurement between REV's worktree and this code (processes stubbed here)."""
    calls = []

    def measured(code, out):
        side = "here" if code == bench_plan.RESULTS.parent.parent else "base"
        calls.append(side)
        total = {"here": 80.0, "base": 100.0}[side] + 5 * calls.count(side)   # later rounds slower: first kept
        row = {"scene": "a", "success": True, "total_ms": total, "length_m": 9.0, "duration_s": 5.0,
               **{f"{k}_ms": total / 4 for k in bench_plan.STAGES}}
        return [row]

    monkeypatch.setattr(bench_plan, "_measured", measured)
    monkeypatch.setattr(bench_plan.subprocess, "run", lambda *a, **k: None)
    rows, note = bench_plan._against("abc1234", rounds=2)
    assert calls == ["base", "here", "base", "here"]
    (row,) = rows
    assert row["total_ms"] == 85.0 and row["abc1234_total_ms"] == 105.0
    assert row["ratio"] == pytest.approx(85 / 105) and row["abc1234_duration_s"] == 5.0
    assert "Against abc1234 in the same run (2 rounds each, alternating): median ratio 0.810" in note
