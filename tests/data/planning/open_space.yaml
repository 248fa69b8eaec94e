# Open space for the heuristic's lower-bound test: no obstacles, only the map edge, far from every path.
name: open_space
map:
  bounds: [-30.0, -30.0, 30.0, 30.0]
  resolution: 0.1
  obstacles: []
start: {x: 10.0, y: 8.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: 0.0, yaw_deg: 90, tolerance: {position: 0.3, yaw_deg: 5}}
