# An obstacle box of zero length.
map:
  bounds: [-20, -10, 20, 10]
  obstacles:
    - box: [0, 5, 0, 1, 0]
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
