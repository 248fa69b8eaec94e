# The model error would leave the simulated rig without a hitch offset (1.159 m - 1.2 m < 0).
disturbances: {model_error: {hitch_offset: -1.2}}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
