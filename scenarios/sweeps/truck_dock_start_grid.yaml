# Where in the yard does backing the EU semitrailer to its dock door succeed from? 12 start poses: four positions
# along the dock row and three distances from it, driving along the row. Every run meets the default disturbances
# with seed 0 (model error included), so the poses differ only by where they start.
version: 1
name: truck_dock_start_grid
scenario: ../truck_dock.yaml
runs: 12
combine: product
axes:
  start.x: [-34.0, -31.0, -28.0, -25.0]   # -28: the scenario's own start
  start.y: [-26.0, -30.0, -34.0]
