"""Blocks that optimal-control problems on the rig share (the NMPC tracker now, trajectory refinement next).

Planning and control are siblings that cannot import each other; both assemble their problems from these:
named vector layouts, a stage-wise NLP builder, the rig's discrete stage, and clearance rows from a distance
field. casadi is imported here and nowhere below.
"""
