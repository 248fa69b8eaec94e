# Both semitrailer presets to the dock of truck_dock.yaml from four yard positions: the report groups the results by
# rig (issue 28's dock case, not yet met: see bench/layouts/truck_dock.yaml).
version: 1
name: truck_dock_rigs
scenario: truck_dock.yaml
runs: 8
combine: product
axes:
  vehicle.preset: [tractor_semitrailer_eu, daycab_53ft]
  start.x: [-28.0, -20.0]
  start.y: [-24.0, -28.0]
