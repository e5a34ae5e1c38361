# The standard suite: a few dozen varied 2-D and 3-D scenes (the shipped scenes, the RotorPy worlds with the
# endpoints of tests/common.py, and generated forests, mazes, U-traps and windows), every optplan planner through
# the whole pipeline, OMPL as the path planner users would pick, RotorPy's MinSnap and minsnap-trajectories as the
# trajectory generators they would pick (fed the waypoints of optplan's first pipeline).
name: standard
description: Varied 2-D and 3-D scenes, optplan's planners through the pipeline, peers beside them.
time_budget_s: 120
scenes:
  - file: ../../scenes/paper-2d.yaml
  - file: ../../scenes/paper-3d.yaml
  - file: ../../scenes/paper-3d-blocked.yaml
  - file: ../../scenes/rotorpy-double-pillar.yaml
  - file: ../../scenes/rotorpy-grid-forest.yaml
  - {rotorpy: ../../scenes/rotorpy/pillar.json, start: [-3.0, 0.0, 1.0], goal: [2.0, 0.0, 1.5]}
  - {rotorpy: ../../scenes/rotorpy/double_pillar.json, start: [-1.125, -4.0, 1.0], goal: [-1.125, 4.0, 1.0]}
  - {rotorpy: ../../scenes/rotorpy/custom_pillars.json, start: [0.0, -5.0, 1.0], goal: [0.0, 5.0, 1.0]}
  - {rotorpy: ../../scenes/rotorpy/grid_forest.json, start: [1.25, 0.25, 1.0], goal: [3.25, 6.25, 1.5]}
  - {rotorpy: ../../scenes/rotorpy/2d_vortex_shedding.json, start: [22.0, 30.0, 3.0], goal: [45.0, 20.0, 3.0]}
  - {family: forest, dimension: 2, seeds: [1, 2, 3, 4]}
  - {family: forest, dimension: 3, seeds: [1, 2, 3, 4], options: {pillars: 16}}
  - {family: maze, dimension: 2, seeds: [1, 2, 3]}
  - {family: maze, dimension: 3, seeds: [1, 2]}
  - {family: u_trap, dimension: 2, seeds: [1, 2, 3]}
  - {family: u_trap, dimension: 3, seeds: [1, 2]}
  - {family: window, dimension: 2, seeds: [1, 2, 3]}
  - {family: window, dimension: 3, seeds: [1, 2, 3]}
matrix:
  planners: [auto, sz, mip]
  smoother_solvers: [ipopt]
  points: [100]
  qp_solvers: [ACTIVE-SET]
peers:
  planners: [RRTConnect, RRTstar]
  trajectories: [rotorpy-minsnap, minsnap-trajectories]
  time_s: 1.0
