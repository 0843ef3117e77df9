"""Orbits the orbit-core tests share (SI; the paper's example converted from km and deg)."""

from __future__ import annotations

import numpy as np

DEG = np.pi / 180.0

# The paper's example (Section 5): servicer parking orbit and target, in the plane i = 5 deg,
# Omega = 10 deg. theta_S(0) = 270 deg is the argument of latitude, so nu = 260 deg; the
# target is circular with argument of latitude 0.
SERVICER = dict(a=7000e3, e=0.05, i=5 * DEG, raan=10 * DEG, argp=10 * DEG, nu=260 * DEG)
TARGET = dict(a=7500e3, e=0.0, i=5 * DEG, raan=10 * DEG, argp=0.0, nu=0.0)
# High-inclination cases the paper does not cover (m = 2 short-period terms are largest there).
HIGH_INC = dict(a=7000e3, e=0.02, i=65 * DEG, raan=40 * DEG, argp=30 * DEG, nu=100 * DEG)
SUN_SYNC = dict(a=7078e3, e=0.001, i=98 * DEG, raan=200 * DEG, argp=80 * DEG, nu=300 * DEG)
EQUATORIAL_CIRCULAR = dict(a=6878e3, e=0.0, i=0.0, raan=0.0, argp=0.0, nu=45 * DEG)
CASES = {'servicer': SERVICER, 'target': TARGET, 'inc65': HIGH_INC, 'inc98': SUN_SYNC,
         'equatorial_circular': EQUATORIAL_CIRCULAR}


def classical(case):
    """[a, e, i, Omega, omega, M] of a case (mean anomaly from its true anomaly, written out here)."""
    e, nu = case['e'], case['nu']
    big_e = np.arctan2(np.sqrt(1 - e * e) * np.sin(nu), e + np.cos(nu))
    return np.array([case['a'], e, case['i'], case['raan'], case['argp'], big_e - e * np.sin(big_e)])


def angle_diff(a, b):
    """a - b wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * (np.asarray(a) - np.asarray(b))))
