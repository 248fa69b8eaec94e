# The goal bay is occupied.
map:
  bounds: [-20, -10, 20, 10]
  obstacles:
    - box: [-5.0, 0.0, 3.0, 2.0, 0]
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
