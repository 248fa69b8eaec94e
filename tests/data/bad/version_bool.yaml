# A boolean where the format version (an integer) belongs; YAML reads `true` as a bool, which equals 1 in Python.
version: true
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
