# Four runs: two start positions times two disturbance seeds.
name: small
scenario: straight.yaml
runs: 4
axes:
  start.x: [5.0, 6.0]
  seed: [0, 1]
