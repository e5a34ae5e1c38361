# RotorPy's double_pillar world (scenes/rotorpy/double_pillar.json), flown straight at one pillar.
name: rotorpy-double-pillar
dimension: 3
bounds: {min: [-3.5, -5.0, -0.5], max: [3.5, 5.0, 3.0]}
start: [-1.125, -4.0, 1.0]
goal: [-1.125, 4.0, 1.0]
clearance: 0.3
field: {beta: 1.0, gamma: 10.0}
obstacles:
  - {type: box, min: [-1.25, -0.125, -0.5], max: [-1.0, 0.125, 3.0]}
  - {type: box, min: [1.0, -0.125, -0.5], max: [1.25, 0.125, 3.0]}
