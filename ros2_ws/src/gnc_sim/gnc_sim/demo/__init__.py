"""Demo graph: a spinning plant and a rate-damping controller (the default scenario)."""
