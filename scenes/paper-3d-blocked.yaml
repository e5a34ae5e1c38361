# The paper's section IV case: three obstacles placed so that there is no line of sight from start to goal.
name: paper-3d-blocked
dimension: 3
bounds: {min: [0, 0, 0], max: [10, 10, 4]}
start: [1, 1, 1.5]
goal: [9, 9, 1.5]
clearance: 0.4
field: {beta: 1.0, gamma: 6.0}
obstacles:
  - {type: box, min: [4.0, 4.0, 0.0], max: [6.0, 6.0, 3.2]}
  - {type: box, min: [2.2, 5.2, 0.0], max: [3.8, 7.5, 4.0]}
  - {type: box, min: [5.2, 2.2, 0.0], max: [7.5, 3.8, 4.0]}
