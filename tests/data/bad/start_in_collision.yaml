# A parked car right where the rig starts.
map:
  bounds: [-20, -10, 20, 10]
  obstacles:
    - box: [8.0, 0.5, 4.5, 1.9, 0]
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
