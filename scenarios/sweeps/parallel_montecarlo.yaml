# How robust is tracking? The parallel scenario from its own start, 200 times, each with its own realisation of
# the default disturbances (steering bias and noise, speed scale error, trailer slip, process and measurement
# noise, initial offset): disturbance seeds 0..199. The plan is the same in every run; only reality differs.
version: 1
name: parallel_montecarlo
scenario: ../parallel.yaml
runs: 200
axes:
  seed: {range: [0, 200]}
