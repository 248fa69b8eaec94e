"""The simulated world: the kinematic plant and the disturbances it meets."""
