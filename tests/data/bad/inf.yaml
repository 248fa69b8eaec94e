# Neither is infinity, even where no range is declared.
map: {bounds: [-20, -10, 20, 10]}
start: {x: .inf, y: 0.0}
goal: {x: -5.0, y: 0.0}
