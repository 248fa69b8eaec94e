# No goal.
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
