"""Layer 1: the simulated vehicle on a path."""
