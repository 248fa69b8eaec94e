"""Blocks the two optimal-control problems on the rig share: the NMPC tracker's and the trajectory refinement's.

Planning and control are siblings that cannot import each other; both assemble their problems from these:
named vector layouts, a stage-wise NLP builder, the rig's discrete stage, and the exact clearance rows of both
bodies (:mod:`stack.optim.exact_clearance`). Below this layer casadi appears only in the symbolic math namespace of the kinematics.
"""
