# Where does the three-point manoeuvre succeed from? 12 start poses in the aisle facing away from the bay, past
# it, where reverse gear alone cannot reach it: four positions along the aisle times three lateral positions, the
# rig pointing along the aisle away from the bay (the 12-pose grid of bench/planner.py). Every run meets the
# default disturbances with seed 0.
version: 1
name: three_point_start_grid
scenario: ../three_point.yaml
runs: 12
combine: product
axes:
  start.x: [6.0, 10.0, 14.0, 18.0]
  start.y: [3.0, 4.5, 6.0]
  start.yaw_deg: [180.0]
