# The trailer body would reach past the hitch: trailer_front >= trailer_wheelbase.
vehicle: {trailer_wheelbase: 2.693, trailer_front: 2.693}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
