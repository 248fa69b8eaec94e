# A short straight reverse in open space with one obstacle to draw: runs take well under a second, so the
# sweep tests can afford real runs on real executors.
name: straight
map:
  bounds: [-8, -5, 16, 5]
  obstacles:
    - box: [-3, 3.5, 3, 1, 0]
start: {x: 5.0, y: 0.0}
goal: {x: -1.0, y: 0.0}
controller: {horizon: 10}
sim: {settle_time: 2}
