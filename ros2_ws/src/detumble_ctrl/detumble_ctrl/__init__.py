"""Magnetorquer detumbling controller: rate feedback and B-dot laws with coil saturation (issue 4)."""
