# Where does the tight-bay manoeuvre succeed from? 63 start poses in the 11 m lane: seven positions along it,
# three lateral positions (1.5 m, 3.0 m and 4.5 m from the lane's centre line towards the bays and away) and
# three headings of the trailer, every combination. Every run meets the default disturbances with seed 0
# (model error included), so the poses differ only by where they start.
version: 1
name: bay_narrow_lane_start_grid
scenario: ../bay_narrow_lane.yaml
runs: 63
combine: product
axes:
  start.x: {linspace: [8.0, 17.0, 7]}       # 8.0, 9.5, ..., 17.0
  start.y: [1.5, 3.0, 4.5]
  start.yaw_deg: [-5.0, 0.0, 5.0]
