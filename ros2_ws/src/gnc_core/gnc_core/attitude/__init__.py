"""Rigid-body attitude dynamics, quaternion kinematics and geomagnetic field models (SI)."""
