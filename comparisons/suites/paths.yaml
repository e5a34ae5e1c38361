# The path-length kinds of issue 13: scenes where the shortest way round is not the obvious one. The forest of 48
# full-height pillars (also the planner-time kind: auto <= 100 ms), the cliff with an overhang (out around the
# shelf's lip and up), the cup (a U-trap opening towards the start, in 3-D: over its rim) and the paper's blocked
# 3-D scene. comparisons/bench_paths.py measures path / shortest reference on these and on the standard suite.
name: paths
description: Path length against the shortest reference on forests, a cliff with an overhang, cups, the blocked scene.
time_budget_s: 120
scenes:
  - {family: forest, dimension: 3, seeds: [0, 1, 2], options: {pillars: 48, size: 20.0, height: 5.0, clearance: 0.4}}
  - {family: cliff, dimension: 3, seeds: [0, 1, 2]}
  - {family: u_trap, dimension: 3, seeds: [0, 1, 2]}
  - file: ../../scenes/paper-3d-blocked.yaml
matrix:
  planners: [auto]
  smoother_solvers: [ipopt]
  points: [100]
  qp_solvers: [ACTIVE-SET]
peers:
  planners: [RRTConnect]
  time_s: 1.0
