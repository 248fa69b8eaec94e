# A section that is not a mapping.
vehicle: [2.9, 1.2]
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
