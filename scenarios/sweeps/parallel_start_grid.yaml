# Where does the parallel manoeuvre succeed from? 63 start poses in the lane ahead of the gap: seven positions
# along the lane, three lateral positions and three headings of the trailer, every combination. It contains the
# 12-pose grid of bench/planner.py (x 12/15/18/21 with (y, yaw) (4.2, 0), (5.0, 5), (5.8, -5)).
# Every run meets the default disturbances with seed 0, so the poses differ only by where they start.
version: 1
name: parallel_start_grid
scenario: ../parallel.yaml
runs: 63
combine: product
axes:
  start.x: {linspace: [12.0, 21.0, 7]}      # 12.0, 13.5, ..., 21.0
  start.y: [4.2, 5.0, 5.8]
  start.yaw_deg: [-5.0, 0.0, 5.0]
