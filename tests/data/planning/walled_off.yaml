# The perpendicular layout with the target bay's mouth closed by a wall between the two neighbours:
# the bay (and the goal in it) is free, but no path leads there.
name: walled_off
map:
  bounds: [-12.0, -8.0, 30.0, 12.0]
  resolution: 0.1
  obstacles:
    - box: [-4.0, -5.0, 5.0, 2.2, 90]
    - box: [4.0, -5.0, 5.0, 2.2, 90]
    - box: [-8.0, -5.0, 5.0, 2.2, 90]
    - box: [8.0, -5.0, 5.0, 2.2, 90]
    - box: [9.0, 11.0, 42.0, 2.0, 0]
    - box: [0.0, -2.4, 6.4, 0.6, 0]      # the wall across the bay mouth, overlapping both neighbours
start: {x: 12.0, y: 4.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: -5.6, yaw_deg: 90, tolerance: {position: 0.3, yaw_deg: 5}}
