# A dead-end corridor 6 m wide with the goal 4.5 m AHEAD of the trailer: reversing can never get there
# (no room to loop; the search exhausts), a short pull forward and a reverse back in can.
name: short_corridor
map:
  bounds: [-4.0, -3.0, 14.0, 3.0]
  resolution: 0.1
  obstacles: []
start: {x: 0.0, y: 0.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 4.5, y: 0.0, yaw_deg: 0, tolerance: {position: 0.3, yaw_deg: 5}}
