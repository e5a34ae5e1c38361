# A U-shaped trap: the start sits inside a deep U whose closed side faces the goal; the way out is the open end,
# away from the goal. The gradient planners (sz, mip) stop with a status; auto's grid search finds the way.
name: trap-2d
dimension: 2
bounds: {min: [0, 0], max: [16, 10]}
start: [6, 5]
goal: [14, 5]
clearance: 0.3
altitude: 1.5
field: {beta: 1.0, gamma: 6.0}
obstacles:
  - {type: box, min: [8.0, 1.5], max: [8.4, 8.5]}     # the bottom of the U, across the line to the goal
  - {type: box, min: [0.8, 8.1], max: [8.4, 8.5]}     # upper arm
  - {type: box, min: [0.8, 1.5], max: [8.4, 1.9]}     # lower arm
