"""Table 1 of Avanzini & Giulietti (JGCD 2012) as named configurations, with every parameter the
paper leaves unstated made explicit (see ``/work/shared/notes/paper-errata.md``, detumbling part).

Each ``case_*`` function returns the keyword arguments of :func:`gnc_core.detumble.simulate.simulate`
for a batch of one spacecraft. The unstated choices and why:

- orbit period 5855 s (Table 1; the Keplerian period of 7021 km is 5854.8 s), dipole constants of
  the paper (``PAPER_DIPOLE``), Earth rotation 7.2921150e-5 rad/s (unstated: IERS value);
- per-axis saturation clipping (its peak sum |m_i| is the paper's 6.0 A m^2), continuous control;
- gain (30) with xi_m at t = 0;
- case A: i = 11 deg (Table 1; the text's "orbit plane = geomagnetic equator" needs 11.44 deg),
  beta_m - raan = 0 and start at the node, which makes xi_m(0) = |i - gamma_m| = 0.44 deg minimal
  and b_O(0) ~ (0, -B0, 0) as the text says;
- case A*: case A with Omega = 0 (b_O frozen, orbit frame inertial);
- case B: i = 65 deg, beta_m = raan = 0 and start at the node (unstated);
- case C: i = 65 deg with the field geometry that puts b along the spin axis e1 at t = 0
  (:func:`case_c_geometry`: beta'_m = 87.14 deg, start 0.1003 orbit after the node, as the errata found).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import fsolve

from ..attitude import field as geomag
from ..attitude import quaternion as quat

MOMENTS = np.array([0.33, 0.37, 0.35])  # J1, J2, J3, kg m^2
MAX_DIPOLE = 2.0  # A m^2 per coil
RADIUS = 7021e3  # m
PERIOD = 5855.0  # s
INCLINATION_A = np.radians(11.0)
INCLINATION_BC = np.radians(65.0)
OMEGA0_AB = np.array([0.604, -0.760, -0.384])  # rad/s
Q0_AB = np.array([-0.062, 0.925, -0.007, 0.375])  # printed, |Q| = 1.00007: normalised by simulate
OMEGA0_C = np.array([1.0, 0.0, 0.0])  # rad/s
Q0_C = np.array([0.525, -0.514, 0.206, 0.646])  # printed, |Q| = 0.99979


def common(duration_orbits: float) -> dict:
    """Spacecraft, orbit and controller settings shared by the examples."""
    return dict(
        moments=MOMENTS, max_dipole=MAX_DIPOLE, radius=RADIUS, period=PERIOD,
        dipole_model=geomag.PAPER_DIPOLE, duration=duration_orbits * PERIOD,
        saturation='clip', control_period=None, gain_xi='initial',
    )


def case_a(duration_orbits: float = 8.0) -> dict:
    return dict(common(duration_orbits), omega0=[OMEGA0_AB], q0=[Q0_AB], inclination=INCLINATION_A,
                raan=0.0, beta_m=0.0, arg_lat0=0.0)


def case_a_star(duration_orbits: float = 3.0) -> dict:
    return dict(case_a(duration_orbits), neglect_field_rotation=True)


def case_b(duration_orbits: float = 3.0) -> dict:
    return dict(common(duration_orbits), omega0=[OMEGA0_AB], q0=[Q0_AB], inclination=INCLINATION_BC,
                raan=0.0, beta_m=0.0, arg_lat0=0.0)


def case_c(duration_orbits: float = 3.0) -> dict:
    beta_prime, arg_lat0 = case_c_geometry()
    return dict(common(duration_orbits), omega0=[OMEGA0_C], q0=[Q0_C], inclination=INCLINATION_BC,
                raan=0.0, beta_m=beta_prime, arg_lat0=arg_lat0)


def case_c_geometry(guess=(np.radians(87.0), 0.6)) -> tuple[float, float]:
    """(beta'_m at t = 0, initial argument of latitude) in rad that put b_B(0) along +e1 for case C.

    Solves b_B(0) x e1 = 0 (two equations, two unknowns) from the initial guess; the errata's
    solution is beta'_m = 87.14 deg, 0.100 orbit after the node.
    """
    q0 = quat.normalize(Q0_C)

    def transverse(x):
        b_orbit = geomag.field_orbit_frame(0.0, RADIUS, 2 * np.pi / PERIOD, INCLINATION_BC, x[0], 0.0, x[1],
                                           geomag.PAPER_DIPOLE)
        b_body = quat.rotate(q0, b_orbit)
        return b_body[1:] / np.linalg.norm(b_body)

    solution, info, status, message = fsolve(transverse, guess, full_output=True, xtol=1e-13)
    if status != 1:
        raise RuntimeError(f'case C field geometry not found: {message}')
    return float(solution[0]), float(np.mod(solution[1], 2 * np.pi))
