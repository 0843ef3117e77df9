"""NMPC guidance with a genetic-algorithm optimiser for multi-impulse J2 rendezvous (issue 3)."""
