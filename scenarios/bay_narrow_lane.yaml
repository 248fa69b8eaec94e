# A tight bay off a narrow lane: the 2.0 m trailer is reversed into a 3.5 m bay between two parked cars, from a
# lane 11 m wide (bay mouth at y = -2.5, the far kerb at y = 8.5). Room for tracking error is 0.75 m a side in the
# bay and little more at its mouth, where the trailer swings past the parked cars' corners.
name: bay_narrow_lane
map:
  bounds: [-14.0, -8.0, 26.0, 10.5]
  resolution: 0.1
  obstacles:
    - box: [-2.85, -5.0, 5.0, 2.2, 90]   # parked car, left of the bay
    - box: [2.85, -5.0, 5.0, 2.2, 90]    # parked car, right of the bay
    - box: [-6.35, -5.0, 5.0, 2.2, 90]   # further bays along the row
    - box: [6.35, -5.0, 5.0, 2.2, 90]
    - box: [9.85, -5.0, 5.0, 2.2, 90]
    - box: [6.0, 9.5, 40.0, 2.0, 0]      # far side of the lane (kerb and wall)
start: {x: 11.0, y: 3.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: -5.4, yaw_deg: 90, tolerance: {position: 0.3, yaw_deg: 5}}
