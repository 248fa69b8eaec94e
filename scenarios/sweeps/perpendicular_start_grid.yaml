# Where does the perpendicular (bay) manoeuvre succeed from? 63 start poses in the aisle: seven positions along
# it, three lateral positions and three headings of the trailer, every combination. It contains the 12-pose grid
# of bench/planner.py (x 8/11/14/17 with (y, yaw) (3.5, 0), (5.0, 5), (6.5, -5)).
# Every run meets the default disturbances with seed 0, so the poses differ only by where they start.
version: 1
name: perpendicular_start_grid
scenario: ../perpendicular.yaml
runs: 63
combine: product
axes:
  start.x: {linspace: [8.0, 17.0, 7]}       # 8.0, 9.5, ..., 17.0
  start.y: [3.5, 5.0, 6.5]
  start.yaw_deg: [-5.0, 0.0, 5.0]
