# Three-point manoeuvre: the perpendicular bay of perpendicular.yaml, but the rig starts in the aisle facing away
# from it. In reverse gear alone the planner needs a 40-55 m loop round the aisle (found in 3.5-20 s, measured by
# bench/planner.py); with both gears (planner.allow_forward) the rig pulls forward past the bay, stops, and reverses
# the trailer in: 21-34 m, the plan has at least one gear change.
name: three_point
map:
  bounds: [-12.0, -8.0, 30.0, 12.0]
  resolution: 0.1
  obstacles:
    - box: [-4.0, -5.0, 5.0, 2.2, 90]    # parked car, left neighbour bay
    - box: [4.0, -5.0, 5.0, 2.2, 90]     # parked car, right neighbour bay
    - box: [-8.0, -5.0, 5.0, 2.2, 90]    # further bays along the row
    - box: [8.0, -5.0, 5.0, 2.2, 90]
    - box: [9.0, 11.0, 42.0, 2.0, 0]     # far side of the aisle (kerb and wall)
start: {x: 12.0, y: 4.0, yaw_deg: 180, hitch_deg: 0}
goal: {x: 0.0, y: -5.6, yaw_deg: 90, tolerance: {position: 0.3, yaw_deg: 5}}
planner:
  allow_forward: true
