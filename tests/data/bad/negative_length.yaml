# A negative length.
vehicle: {trailer_wheelbase: -2.7}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
