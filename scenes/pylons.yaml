# A field of 30 vertical cylinders (pylons, trees) with a building among them (issue 14).
name: pylons
dimension: 3
bounds:
  min: [0, 0, 0]
  max: [40, 30, 12]
start: [1.0, 15.0, 2.0]
goal: [39.0, 15.0, 3.0]
clearance: 0.5
field: {beta: 1.0, gamma: 6.0}
obstacles:
- type: cylinder
  center: [3.5, 9.0]
  radius: 0.4
  z: [0.0, 7.5]
- type: cylinder
  center: [6.38, 5.19]
  radius: 0.69
  z: [0.0, 6.9]
- type: cylinder
  center: [5.4, 10.62]
  radius: 0.3
  z: [0.0, 9.3]
- type: cylinder
  center: [6.89, 14.9]
  radius: 0.45
  z: [0.0, 7.1]
- type: cylinder
  center: [5.26, 20.34]
  radius: 0.55
  z: [0.0, 8.2]
- type: cylinder
  center: [7.49, 26.88]
  radius: 0.61
  z: [0.0, 10.0]
- type: cylinder
  center: [10.75, 2.98]
  radius: 0.61
  z: [0.0, 6.2]
- type: cylinder
  center: [10.21, 9.54]
  radius: 0.53
  z: [0.0, 9.7]
- type: cylinder
  center: [11.99, 15.04]
  radius: 0.55
  z: [0.0, 7.0]
- type: cylinder
  center: [10.14, 19.58]
  radius: 0.65
  z: [0.0, 6.8]
- type: cylinder
  center: [11.21, 24.51]
  radius: 0.72
  z: [0.0, 6.6]
- type: cylinder
  center: [16.5, 5.14]
  radius: 0.55
  z: [0.0, 9.4]
- type: cylinder
  center: [17.62, 10.23]
  radius: 0.35
  z: [0.0, 8.2]
- type: cylinder
  center: [15.88, 20.16]
  radius: 0.46
  z: [0.0, 6.6]
- type: cylinder
  center: [18.15, 25.64]
  radius: 0.79
  z: [0.0, 8.4]
- type: cylinder
  center: [23.12, 4.41]
  radius: 0.64
  z: [0.0, 6.6]
- type: cylinder
  center: [22.62, 8.72]
  radius: 0.5
  z: [0.0, 6.4]
- type: cylinder
  center: [24.2, 14.15]
  radius: 0.64
  z: [0.0, 7.2]
- type: cylinder
  center: [23.92, 20.99]
  radius: 0.37
  z: [0.0, 9.4]
- type: cylinder
  center: [24.13, 27.21]
  radius: 0.58
  z: [0.0, 6.6]
- type: cylinder
  center: [27.48, 5.28]
  radius: 0.58
  z: [0.0, 6.7]
- type: cylinder
  center: [29.55, 9.92]
  radius: 0.58
  z: [0.0, 7.5]
- type: cylinder
  center: [28.13, 14.22]
  radius: 0.32
  z: [0.0, 9.5]
- type: cylinder
  center: [28.3, 20.64]
  radius: 0.46
  z: [0.0, 9.0]
- type: cylinder
  center: [26.98, 25.62]
  radius: 0.32
  z: [0.0, 6.5]
- type: cylinder
  center: [35.4, 4.47]
  radius: 0.51
  z: [0.0, 8.1]
- type: cylinder
  center: [35.12, 9.03]
  radius: 0.6
  z: [0.0, 8.7]
- type: cylinder
  center: [33.57, 15.06]
  radius: 0.68
  z: [0.0, 9.6]
- type: cylinder
  center: [32.95, 21.8]
  radius: 0.3
  z: [0.0, 9.0]
- type: cylinder
  center: [34.93, 24.91]
  radius: 0.51
  z: [0.0, 9.3]
- type: box
  min: [18.0, 12.0, 0.0]
  max: [22.0, 16.0, 5.0]
