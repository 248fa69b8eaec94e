# A boolean is not a number.
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0, yaw_deg: true}
goal: {x: -5.0, y: 0.0}
