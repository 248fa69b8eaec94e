# Both semitrailer presets to the dock of scenarios/truck_dock.yaml from four yard positions: the report groups the
# results by rig (`stack-sweep bench/layouts/truck_dock_rigs.yaml`; the 53 ft rig does not yet reach the door).
version: 1
name: truck_dock_rigs
scenario: ../../scenarios/truck_dock.yaml
runs: 8
combine: product
axes:
  vehicle.preset: [tractor_semitrailer_eu, daycab_53ft]
  start.x: [-28.0, -20.0]
  start.y: [-26.0, -30.0]
