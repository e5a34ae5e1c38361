"""The free-knots table of comparisons/bench_minsnap.py on one shipped scene: its rows say what the plans did."""

from __future__ import annotations

import apf
from comparisons import bench_minsnap


def test_the_free_knots_rows_compare_the_pieces_on_the_same_paths(monkeypatch):
    scene = apf.load_scene("scenes/paper-2d.yaml")
    monkeypatch.setattr(bench_minsnap, "_duration_scenes", lambda: [("paper-2d", scene)])
    rows = bench_minsnap.bench_knots(vehicles=("px4-default",))
    assert [r["pieces"] for r in rows] == list(bench_minsnap.KNOTS)
    one, *more = rows
    assert one["duration_change_median"] == 1.0
    for r in rows:
        assert r["scenes"] == r["feasible"] == r["flown"] == r["flown_ok"] == 1
        assert r["ratio_gmean"] >= 1.0            # TOPP-RA's time on the same path is a lower bound
    assert all(r["duration_change_max"] < 1.0 for r in more)   # paper-2d flies faster with free knots
