# A steering limit beyond what a car can do.
vehicle: {max_steer_deg: 95}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
