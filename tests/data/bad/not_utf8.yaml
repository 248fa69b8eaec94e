# Latin-1, not UTF-8: é
map: {bounds: [-20, -10, 20, 10]}
