"""The path and scale benchmarks' row functions run on one small scene and fill every column (no timing checks)."""

from __future__ import annotations

import pytest

from apf import scene_from_dict
from comparisons import bench_paths, bench_scale
from comparisons.cells import peer_available
from comparisons.reference import shortest_reference

pytestmark = pytest.mark.skipif(not peer_available("ompl"), reason="OMPL (the peers extra) is not installed")

WALL = {"name": "wall-3d", "dimension": 3, "bounds": {"min": [0, 0, 0], "max": [10, 4, 4]}, "start": [2, 2, 1],
        "goal": [8, 2, 1], "clearance": 0.3,
        "obstacles": [{"type": "box", "min": [4.8, 0, 0], "max": [5.2, 4, 2]}]}


def test_measure_fills_a_row_with_ratios_against_the_reference():
    scene = scene_from_dict(WALL)
    ref = shortest_reference(scene, time_s=0.3, shorten_s=2.0)
    row = bench_paths.measure(scene, ref, bitstar_s=0.2, rrtconnect_s=2.0, limit_s=1e-9)
    assert row["scene"] == "wall-3d" and row["obstacles"] == 1
    assert set(bench_paths.COLUMNS) >= set(row) - {"scene", "obstacles"}
    assert row["reference_m"] == pytest.approx(ref.length_m, abs=1e-4)
    for key in ("planner_ratio", "rrtconnect_ratio", "bitstar_ratio"):
        assert isinstance(row[key], float) and row[key] > 0.9, key   # the reference is (close to) the shortest
    assert isinstance(row["stage_s"], float) and isinstance(row["rrtconnect_s"], float)
    assert "ms > 0 ms" in row["over_limits"]            # the impossible time limit is reported as broken
    if isinstance(row["smoothed_ratio"], float) and row["smoothed_ratio"] > bench_paths.RATIO_LIMIT:
        assert "smoothed/reference" in row["over_limits"]


def test_run_and_the_tables_notes_cover_every_column(tmp_path):
    entry = bench_paths.Entry("inline", "wall", scene_from_dict(WALL), None)
    refs = bench_paths.references([entry.scene], cache=tmp_path / "refs.csv",
                                  options={"time_s": 0.3, "shorten_s": 2.0})
    rows = bench_paths.run([entry], refs, bitstar_s=0.2, rrtconnect_s=2.0, warmup=False)
    assert len(rows) == 1 and rows[0]["suite"] == "inline" and rows[0]["kind"] == "wall"
    assert all(f"`{c}`" in bench_paths.legend(rows[0]) for c in rows[0])
    assert "rows over a limit" in bench_paths.summary(rows)
    assert (tmp_path / "refs.csv").exists()                      # the reference went into the cache


def test_the_suites_entries_carry_kinds_and_limits():
    items = bench_paths.entries(["paths"], ["forest-3d-s0", "cliff-3d-s0", "paper-3d-blocked"])
    assert [(e.kind, e.limit_s) for e in items] == [("forest", bench_paths.FOREST_LIMIT_S), ("cliff", None),
                                                    ("blocked", None)]
    scale = bench_paths.entries(["clutter"], ["city-3d-1000-s0", "bigforest-3d-100-s1"], kind=bench_scale._kind,
                                limit=bench_scale._limit)
    assert [(e.kind, e.limit_s) for e in scale] == [("city", bench_scale.LIMIT_S), ("big_forest", None)]
