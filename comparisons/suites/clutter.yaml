# Planning at scale (issue 13): 100, 300 and 1,000 boxes over 200 x 200 x 40 m, as city blocks (buildings on a
# street grid, some as tall as the bounds) and as forests of full-height pillars, two seeds each.
# comparisons/bench_scale.py measures the auto planner's time and path / shortest reference on them, beside OMPL
# RRTConnect and BIT* in the same run (acceptance: 1,000 boxes planned in <= 1 s).
name: clutter
description: City blocks and forests of 100, 300 and 1,000 boxes over 200 x 200 x 40 m.
time_budget_s: 300
scenes:
  - {family: city, dimension: 3, seeds: [0, 1], options: {boxes: 100}}
  - {family: city, dimension: 3, seeds: [0, 1], options: {boxes: 300}}
  - {family: city, dimension: 3, seeds: [0, 1], options: {boxes: 1000}}
  - {family: big_forest, dimension: 3, seeds: [0, 1], options: {boxes: 100}}
  - {family: big_forest, dimension: 3, seeds: [0, 1], options: {boxes: 300}}
  - {family: big_forest, dimension: 3, seeds: [0, 1], options: {boxes: 1000}}
matrix:
  planners: [auto]
  smoother_solvers: [ipopt]
  points: [100]
  qp_solvers: [ACTIVE-SET]
peers:
  planners: [RRTConnect]
  time_s: 30.0
