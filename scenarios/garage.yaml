# Backing the trailer into a garage: a 3.5 m wide garage off an 11 m yard (its mouth at y = -2.5, the far kerb at
# y = 8.5), the goal with the trailer's rear face 0.3 m from the garage's back wall. The optimisers see both
# bodies' exact outlines, so the plan is refined up to the wall and the tracker backs up to it.
name: garage
map:
  bounds: [-14.0, -9.0, 26.0, 10.5]
  resolution: 0.1
  obstacles:
    - box: [0.0, -6.95, 4.5, 0.5, 0]      # back wall, inner face at y = -6.7
    - box: [-2.0, -4.6, 0.5, 4.2, 0]      # left wall, inner face at x = -1.75
    - box: [2.0, -4.6, 0.5, 4.2, 0]       # right wall, inner face at x = 1.75
    - box: [-6.35, -5.0, 5.0, 2.2, 90]    # parked cars beside the garage
    - box: [6.35, -5.0, 5.0, 2.2, 90]
    - box: [6.0, 9.5, 40.0, 2.0, 0]       # far side of the yard (kerb and wall)
start: {x: 11.0, y: 3.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: -5.4, yaw_deg: 90, tolerance: {position: 0.3, yaw_deg: 5}}
