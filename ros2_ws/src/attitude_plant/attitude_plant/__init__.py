"""Attitude plant: a rigid spacecraft in the tilted-dipole geomagnetic field of a circular orbit, driven by magnetorquer dipole commands (issue 4)."""
