# The trailer axle is inside the map but the car sticks out of it.
map: {bounds: [-20, -10, 20, 10]}
start: {x: 15.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
