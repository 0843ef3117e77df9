"""Magnetorquer detumbling: control laws, gain design, saturation and metrics (SI)."""
