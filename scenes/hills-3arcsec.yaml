# A 1.8 km hop over a ridge in rolling hills (synthetic 3 arc-second DEM in EPSG:4326 at 32.7 N, cells of about
# 93 m x 78 m, int16 with nodata outside the area of interest: hills-3arcsec.tif, written by
# python -m comparisons.terrain_scenes). Start and goal 50 m above the ground. ENU about the DEM's centre, heights
# taken as ellipsoidal.
name: hills-3arcsec
dimension: 3
origin: {lat: 32.699583, lon: -116.799583, alt: 0}
bounds: {min: [-1300, -800, 250], max: [1300, 800, 1000]}
start: [-950, -250, 443]
goal: [830, 230, 460]
clearance: 10
field: {beta: 1, gamma: 0.1}
obstacles:
  - {type: terrain, file: hills-3arcsec.tif}
