# parallel_montecarlo.yaml with the real-time iteration tracker (controller.solver: rti, one Gauss-Newton QP per
# period on generated C) in place of IPOPT to convergence: the same 200 disturbance seeds, so the two tables compare
# the backends run for run.
version: 1
name: parallel_montecarlo_rti
scenario: ../parallel.yaml
runs: 200
overrides:
  controller.solver: rti
axes:
  seed: {range: [0, 200]}
