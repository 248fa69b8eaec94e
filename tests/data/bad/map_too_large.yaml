# 100 km square at 1 cm: 10^14 cells.
map: {bounds: [0, 0, 100000, 100000], resolution: 0.01}
start: {x: 5.0, y: 5.0}
goal: {x: 50.0, y: 50.0}
