# The paper's 2-D case (its figures 6 and 10): two obstacles beside and across the straight line.
name: paper-2d
dimension: 2
bounds: {min: [0, 0], max: [10, 10]}
start: [1, 5]
goal: [9, 5]
clearance: 0.3
altitude: 1.5
field: {beta: 1.0, gamma: 6.0}
obstacles:
  - {type: box, min: [3.0, 4.2], max: [4.5, 7.0]}
  - {type: box, min: [6.0, 3.0], max: [7.5, 5.8]}
