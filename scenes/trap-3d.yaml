# A 3-D trap: the start sits in a long lidded box open only at the far end (x = -3), the closed end facing the
# goal. sz and mip stop with a status (the detour out of the open end is longer than their no-progress budget,
# and moving points cannot leave through the closed end); auto's grid search finds the way out.
name: trap-3d
dimension: 3
bounds: {min: [-5, 0, 0], max: [14, 10, 5]}
start: [6.5, 5, 1.5]
goal: [12, 5, 1.5]
clearance: 0.3
field: {beta: 1.0, gamma: 6.0}
obstacles:
  - {type: box, min: [7.7, 2.5, 0.0], max: [8.0, 7.5, 4.0]}   # the closed end, towards the goal
  - {type: box, min: [-3.0, 2.5, 0.0], max: [8.0, 2.8, 4.0]}   # side walls
  - {type: box, min: [-3.0, 7.2, 0.0], max: [8.0, 7.5, 4.0]}
  - {type: box, min: [-3.0, 2.5, 3.7], max: [8.0, 7.5, 4.0]}   # lid
