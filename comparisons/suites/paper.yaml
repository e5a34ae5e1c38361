# The source paper's scenes: its 2-D case (figures 6 and 10) and its 3-D cases (figures 7 and 11, and the
# three-obstacle configuration without line of sight of section IV). The paper ran the safe-zone (SZ) and the
# moving-independent-points (MIP) planners in MATLAB: 0.82 s against 2.17 s. sz-paper and mip-paper are its
# methods as published (comparisons.suite.PAPER_METHODS); sz and mip this project's.
name: paper
description: The paper's scenes, SZ against MIP, through the whole pipeline, with the peers beside them.
time_budget_s: 120
scenes:
  - file: ../../scenes/paper-2d.yaml
  - file: ../../scenes/paper-3d.yaml
  - file: ../../scenes/paper-3d-blocked.yaml
matrix:
  planners: [sz, mip, sz-paper, mip-paper]
  smoother_solvers: [ipopt]
  points: [100]
  qp_solvers: [ACTIVE-SET, OSQP]
peers:
  planners: [RRTConnect, RRTstar]
  trajectories: [rotorpy-minsnap, minsnap-trajectories]
  time_s: 1.0
