# An L-shaped (concave) obstacle; it must be split into convex parts.
map:
  bounds: [-20, -10, 20, 10]
  obstacles:
    - polygon: [[0, 4], [4, 4], [4, 5], [1, 5], [1, 8], [0, 8]]
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
