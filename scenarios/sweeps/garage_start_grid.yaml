# Where does backing up to the garage's back wall succeed from? 63 start poses in the yard: seven positions along
# it, three lateral positions and three headings of the trailer, every combination. Every run meets the default
# disturbances with seed 0 (model error included), so the poses differ only by where they start.
version: 1
name: garage_start_grid
scenario: ../garage.yaml
runs: 63
combine: product
axes:
  start.x: {linspace: [8.0, 17.0, 7]}       # 8.0, 9.5, ..., 17.0
  start.y: [1.5, 3.0, 4.5]
  start.yaw_deg: [-5.0, 0.0, 5.0]
