# A sea cliff near Longyearbyen, Svalbard (synthetic 1 m DEM in UTM zone 33N, sea-cliff.tif, written by
# python -m comparisons.terrain_scenes): from 6 m above the beach (~2 m) over a wavy 45 m face at ~70 degrees
# with two gullies to 6 m above the plateau (~47 m) beyond the edge. ENU about the DEM's centre, heights taken as
# ellipsoidal.
name: sea-cliff
dimension: 3
origin: {lat: 78.199995, lon: 15.600155, alt: 0}
bounds: {min: [-95, -115, 0], max: [95, 115, 75]}
start: [-30, -90, 7.9]
goal: [35, 80, 54.8]
clearance: 2
field: {beta: 1, gamma: 4}
obstacles:
  - {type: terrain, file: sea-cliff.tif}
