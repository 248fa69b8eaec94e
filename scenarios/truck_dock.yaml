# A semitrailer backed from the yard to a door of a row of loading docks, between parked trailers: the EU
# tractor-semitrailer (16.5 m, the trailer's body over the fifth wheel) starts in the yard driving along the dock
# face, and its trailer must end with its rear 0.3 m from the dock face at the middle door. The doors are 4 m
# apart; the trailers at the doors either side leave 1.4 m to each side of ours. Both gears: a driver pulls past
# and swings the tractor out before reversing in.
name: truck_dock
vehicle: {preset: tractor_semitrailer_eu}
map:
  bounds: [-45.0, -52.0, 45.0, 1.0]
  resolution: 0.2
  obstacles:
    - box: [0.0, 0.5, 90.0, 1.0, 0]        # the dock face (building wall) along y = 0
    - box: [-8.0, -7.1, 13.6, 2.6, 90]     # parked semitrailers at the doors x = -8, -4, 4, 8 (rear 0.3 m off)
    - box: [-4.0, -7.1, 13.6, 2.6, 90]
    - box: [4.0, -7.1, 13.6, 2.6, 90]
    - box: [8.0, -7.1, 13.6, 2.6, 90]
    - box: [0.0, -51.5, 90.0, 1.0, 0]      # the yard's far fence, 51 m from the dock face
start: {x: -28.0, y: -30.0, yaw_deg: 0, hitch_deg: 0}
goal: {x: 0.0, y: -4.6, yaw_deg: -90, tolerance: {position: 0.3, yaw_deg: 3}}
planner: {allow_forward: true}
