# The paper's 3-D case (its figures 7 and 11): obstacles of different field strength on the way.
name: paper-3d
dimension: 3
bounds: {min: [0, 0, 0], max: [10, 10, 5]}
start: [1, 2, 1]
goal: [9, 8, 3]
clearance: 0.4
field: {beta: 1.0, gamma: 6.0}
obstacles:
  - {type: box, center: [3.5, 3.5, 1.5], size: [1.5, 1.5, 3.0]}
  - {type: box, center: [6.0, 5.5, 2.5], size: [1.5, 2.0, 2.0], beta: 2.0, gamma: 4.0}
  - {type: box, center: [5.0, 8.0, 1.0], size: [2.0, 1.5, 2.0], beta: 0.5}
