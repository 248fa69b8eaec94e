# The model error would leave the simulated rig without a hitch offset (0.95 m - 0.96 m < 0).
vehicle: {hitch_offset: 0.95, rear_overhang: 0.9}
disturbances: {model_error: {hitch_offset: -0.96}}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
