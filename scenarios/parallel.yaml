# Kerbside parallel gap: the trailer is reversed into a gap between two parked vehicles along the kerb
# (the map's lower edge, y = 0); the rig starts in the lane, ahead of the gap.
name: parallel
map:
  bounds: [-14.0, 0.0, 30.0, 9.0]
  resolution: 0.1
  obstacles:
    - box: [-4.6, 1.2, 4.8, 1.9, 0]     # parked car behind the gap
    - box: [-10.2, 1.2, 4.8, 1.9, 0]
    - box: [13.0, 1.2, 4.8, 1.9, 0]     # parked car ahead of the gap
    - box: [19.0, 1.2, 5.2, 2.0, 0]
    - box: [8.0, 8.6, 44.0, 0.8, 0]     # far kerb
start: {x: 12.0, y: 4.6, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: 1.4, yaw_deg: 0, tolerance: {position: 0.3, yaw_deg: 5}}

