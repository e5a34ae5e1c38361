# Photographs of the sea cliff of sea-cliff.yaml (the same synthetic 1 m DEM) for structure-from-motion: a 60 m
# stretch of the face with its western gully, 8 m to 38 m high, at 1 cm/px, 75 % front and 65 % side overlap, in a
# horizontal pass and one 30 degrees down (optplan survey scenes/sea-cliff-survey.yaml). No goal: the survey
# returns to its start, 6 m above the beach.
name: sea-cliff-survey
dimension: 3
# The DEM's heights are above mean sea level; the EGM96 geoid lies 32.19 m above the WGS84 ellipsoid here, so the
# origin (at sea level) is 32.19 m above the ellipsoid and the mission's altitudes are above mean sea level.
origin: {lat: 78.199995, lon: 15.600155, alt: 32.19, geoid_height_m: 32.19}
bounds: {min: [-95, -115, 0], max: [95, 115, 75]}
start: [-30, -90, 7.9]
clearance: 2
field: {beta: 1, gamma: 4}
obstacles:
  - {type: terrain, file: sea-cliff.tif, heights: geoid}
survey:
  target: {region: [[-60, -40], [0, -40], [0, 30], [-60, 30]], z: [8, 38], min_slope_deg: 40}
  gsd_cm: 1.0
  overlap: {front: 0.75, side: 0.65}
  pitches_deg: [0, -30]
  camera: sony-a6000-16mm
  coverage: 0.95
  max_flight_min: 30      # a survey quadrotor's battery, take-off to landing; 20 % kept in reserve: 24 min a flight
