# A misspelt key (whee_base) inside a section.
vehicle: {whee_base: 2.9}
map: {bounds: [-20, -10, 20, 10]}
start: {x: 5.0, y: 0.0}
goal: {x: -5.0, y: 0.0}
