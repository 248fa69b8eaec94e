# A start hitch angle beyond the jackknife guard.
vehicle: {max_hitch_deg: 45}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0, hitch_deg: 50}
goal: {x: -5.0, y: 0.0}
