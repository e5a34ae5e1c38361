# The scaling suite: how the smoother's and minimum snap's times grow with the number of smoothed points (and so
# of trajectory segments), on forests of growing density. Figures: time against points, log-log.
name: scaling
description: Smoother and minimum-snap time against the number of points, on forests of growing density.
time_budget_s: 300
scenes:
  - file: ../../scenes/paper-3d-blocked.yaml
  - {family: forest, dimension: 2, seeds: [11], options: {pillars: 8}}
  - {family: forest, dimension: 3, seeds: [12], options: {pillars: 16}}
  - {family: forest, dimension: 3, seeds: [13], options: {pillars: 32, size: 14.0}}
matrix:
  planners: [auto]
  smoother_solvers: [ipopt]
  points: [25, 50, 100, 200, 400]
  qp_solvers: [ACTIVE-SET]
