# RotorPy's grid_forest world (scenes/rotorpy/grid_forest.json): 12 pillars 0.5 m square, 1.5 m apart.
# The straight line from start to goal grazes a pillar.
name: rotorpy-grid-forest
dimension: 3
bounds: {min: [0, 0, 0], max: [4.5, 6.5, 3.0]}
start: [1.25, 0.25, 1.0]
goal: [3.25, 6.25, 1.5]
clearance: 0.3
field: {beta: 1.0, gamma: 10.0}
obstacles:
  - {type: box, min: [0.0, 0.0, 0.0], max: [0.5, 0.5, 3.0]}
  - {type: box, min: [0.0, 2.0, 0.0], max: [0.5, 2.5, 3.0]}
  - {type: box, min: [0.0, 4.0, 0.0], max: [0.5, 4.5, 3.0]}
  - {type: box, min: [0.0, 6.0, 0.0], max: [0.5, 6.5, 3.0]}
  - {type: box, min: [2.0, 0.0, 0.0], max: [2.5, 0.5, 3.0]}
  - {type: box, min: [2.0, 2.0, 0.0], max: [2.5, 2.5, 3.0]}
  - {type: box, min: [2.0, 4.0, 0.0], max: [2.5, 4.5, 3.0]}
  - {type: box, min: [2.0, 6.0, 0.0], max: [2.5, 6.5, 3.0]}
  - {type: box, min: [4.0, 0.0, 0.0], max: [4.5, 0.5, 3.0]}
  - {type: box, min: [4.0, 2.0, 0.0], max: [4.5, 2.5, 3.0]}
  - {type: box, min: [4.0, 4.0, 0.0], max: [4.5, 4.5, 3.0]}
  - {type: box, min: [4.0, 6.0, 0.0], max: [4.5, 6.5, 3.0]}
