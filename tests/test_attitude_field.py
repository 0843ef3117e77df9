"""Tilted-dipole field: Eq. (5) against a first-principles Earth-fixed dipole in ECI, its time
derivative against finite differences, the bound (27), B0 of the errata, and the mean |b|."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import quad

from gnc_core.attitude import field
from gnc_core.attitude import quaternion as quat

RADIUS = 7021e3  # Table 1, m
ORBIT_RATE = 2 * np.pi / 5855.0  # Table 1, rad/s
PAPER = field.PAPER_DIPOLE
B0 = field.equatorial_field(RADIUS, PAPER)


def random_geometry(n=500, seed=21):
    rng = np.random.default_rng(seed)
    return dict(
        t=rng.uniform(0.0, 86400.0, n),
        inclination=rng.uniform(0.0, np.pi, n),
        raan=rng.uniform(-np.pi, np.pi, n),
        beta_m=rng.uniform(-np.pi, np.pi, n),
        arg_lat0=rng.uniform(-np.pi, np.pi, n),
    )


def test_equatorial_field_matches_the_errata_value():
    # Errata: B0 = M_earth / r_c^3 = 2.2647e-5 T for r_c = 7021 km (printed to 5 digits).
    assert B0 == pytest.approx(2.2647e-5, abs=0.5e-9)


def test_eq5_equals_the_eci_dipole_rotated_into_the_orbit_frame():
    # Independent truth: the dipole field (M/r^3)(3 (m.r) r - m) of an Earth-fixed moment in ECI,
    # at a circular-orbit position, rotated into F_O built from r and v. 500 random geometries over
    # a day (Earth rotating). The two share only the angle definitions; they must agree to
    # round-off (a few ulp of B0 through ~10 operations: 1e-13 relative).
    g = random_geometry()
    b_orbit = field.field_orbit_frame(g['t'], RADIUS, ORBIT_RATE, g['inclination'], g['beta_m'], g['raan'], g['arg_lat0'], PAPER)
    position, velocity = field.circular_orbit_eci(g['t'], RADIUS, ORBIT_RATE, g['inclination'], g['raan'], g['arg_lat0'])
    b_eci = field.field_eci(position, g['t'], g['beta_m'], PAPER)
    rotated = np.einsum('...ij,...j->...i', field.orbit_frame_from_eci(position, velocity), b_eci)
    assert np.max(np.abs(b_orbit - rotated)) < 1e-13 * B0


def test_expanded_field_is_eq5_written_with_xi_and_eta():
    # (5) literally, with xi_m and eta_m from its three relations (atan2), against the expanded form.
    g = random_geometry(seed=22)
    xi, eta, _ = field.magnetic_geometry(g['t'], g['inclination'], g['beta_m'], g['raan'], PAPER)
    phase = g['arg_lat0'] + ORBIT_RATE * g['t'] - eta
    literal = B0 * np.stack([np.sin(xi) * np.cos(phase), -np.cos(xi), 2 * np.sin(xi) * np.sin(phase)], axis=-1)
    expanded = field.field_orbit_frame(g['t'], RADIUS, ORBIT_RATE, g['inclination'], g['beta_m'], g['raan'], g['arg_lat0'], PAPER)
    assert np.max(np.abs(literal - expanded)) < 1e-13 * B0
    # xi_m lies between |i - gamma| and i + gamma (spherical triangle), as the paper's case B says (54..76 deg).
    assert np.all(xi >= np.abs(g['inclination'] - PAPER.tilt) - 1e-12)
    assert np.all(xi <= g['inclination'] + PAPER.tilt + 1e-12)


def test_equatorial_orbit_of_an_untilted_dipole_sees_a_northward_field():
    # Hand-derived: gamma = 0, i = 0: b is horizontal, along the orbit normal (north), i.e. -y_O.
    untilted = field.DipoleModel(moment=PAPER.moment, tilt=0.0)
    b = field.field_orbit_frame(np.linspace(0, 5855, 7), RADIUS, ORBIT_RATE, 0.0, model=untilted)
    assert np.allclose(b, [0.0, -B0, 0.0], rtol=0.0, atol=1e-15 * B0)


def test_field_rate_matches_central_differences():
    # Central difference with h = 0.5 s: truncation ~ (2 Omega h)^2 / 6 ~ 2e-7 of |db/dt| ~ 2 Omega B0;
    # the Earth-rotation terms are 15x slower. Tolerance 1e-6 of Omega B0.
    g = random_geometry(seed=23)
    args = (RADIUS, ORBIT_RATE, g['inclination'], g['beta_m'], g['raan'], g['arg_lat0'], PAPER)
    h = 0.5
    central = (field.field_orbit_frame(g['t'] + h, *args) - field.field_orbit_frame(g['t'] - h, *args)) / (2 * h)
    assert np.max(np.abs(field.field_orbit_frame_rate(g['t'], *args) - central)) < 1e-6 * ORBIT_RATE * B0


@pytest.mark.parametrize('inclination_deg', [20.0, 65.0, 98.0])
def test_eq27_max_of_the_field_direction_rate_is_two_omega_sin_xi(inclination_deg):
    # (27): over one orbit with frozen geometry, max ||B|| of (20) equals 2 Omega sin xi_m. B is built
    # from b_O and db_O/dt and its spectral norm taken with eigvalsh; 20001 samples over the orbit
    # leave a sampling error ~ (2 pi / 20000)^2 of the peak; tolerance 1e-5 relative.
    frozen = field.DipoleModel(moment=PAPER.moment, tilt=PAPER.tilt, earth_rate=0.0)
    t = np.linspace(0.0, 5855.0, 20001)
    args = (RADIUS, ORBIT_RATE, np.radians(inclination_deg), 0.7, 0.2, 0.0, frozen)
    b, b_dot = field.field_orbit_frame(t, *args), field.field_orbit_frame_rate(t, *args)
    norm2 = np.sum(b * b, axis=-1)[:, None, None]
    outer = b_dot[:, :, None] * b[:, None, :]
    radial = np.sum(b_dot * b, axis=-1)[:, None, None] * b[:, :, None] * b[:, None, :]
    matrix = (outer + outer.transpose(0, 2, 1) - 2 * radial / norm2) / norm2
    peak = np.max(np.abs(np.linalg.eigvalsh(matrix)))
    xi, _, _ = field.magnetic_geometry(0.0, np.radians(inclination_deg), 0.7, 0.2, frozen)
    assert peak == pytest.approx(2 * ORBIT_RATE * np.sin(xi), rel=1e-5)


def test_mean_field_magnitude_equals_quadrature_of_eq5():
    # Truth: scipy quad of |b_O| over one orbit with frozen geometry (quad's error ~1e-14).
    frozen = field.DipoleModel(moment=PAPER.moment, tilt=PAPER.tilt, earth_rate=0.0)
    inclination, beta_m = np.radians(65.0), 0.4
    xi, _, _ = field.magnetic_geometry(0.0, inclination, beta_m, 0.0, frozen)

    def magnitude(t):
        return np.linalg.norm(field.field_orbit_frame(t, RADIUS, ORBIT_RATE, inclination, beta_m, model=frozen))

    period = 2 * np.pi / ORBIT_RATE
    expected = quad(magnitude, 0.0, period, epsabs=0.0, epsrel=1e-12, limit=200)[0] / period
    assert field.mean_field_magnitude(RADIUS, xi, PAPER) == pytest.approx(expected, rel=1e-10)


def test_body_field_rate_matches_differences_along_a_rotation():
    # d/dt (T_BO(t) b_O(t)) for a body turning at a constant relative rate w_r: T_BO(t) = exp(-[w x] t) T_BO(0),
    # built here with scipy-free Rodrigues; central difference h = 1e-3 s, truncation ~ (|w| h)^2 / 6 ~ 2e-7.
    g = dict(inclination=np.radians(65.0), beta_m=0.3, raan=0.1, arg_lat0=0.2)
    args = (RADIUS, ORBIT_RATE, g['inclination'], g['beta_m'], g['raan'], g['arg_lat0'], PAPER)
    w = np.array([0.3, -0.5, 0.8])
    q0 = quat.normalize([0.1, 0.2, -0.3, 0.9])

    def attitude(t):
        angle = np.linalg.norm(w) * t
        axis = w / np.linalg.norm(w)
        # body frame turning at +w relative to O: Q(t) = Q_step(t) * Q0 with Q_step about axis by angle
        return quat.multiply(np.concatenate([axis * np.sin(angle / 2), [np.cos(angle / 2)]]), q0)

    def body_field(t):
        return quat.rotate(attitude(t), field.field_orbit_frame(t, *args))

    t, h = 100.0, 1e-3
    central = (body_field(t + h) - body_field(t - h)) / (2 * h)
    analytic = field.field_body_rate(attitude(t), w, body_field(t), field.field_orbit_frame_rate(t, *args))
    assert np.max(np.abs(analytic - central)) < 1e-6 * np.linalg.norm(w) * B0


def test_circular_orbit_starts_at_the_node_and_moves_north():
    position, velocity = field.circular_orbit_eci(0.0, RADIUS, ORBIT_RATE, np.radians(65.0), raan=0.5)
    assert np.allclose(position, RADIUS * np.array([np.cos(0.5), np.sin(0.5), 0.0]))
    assert velocity[2] > 0.0 and np.linalg.norm(velocity) == pytest.approx(RADIUS * ORBIT_RATE)


def test_bad_inputs_are_rejected_by_name():
    with pytest.raises(ValueError, match='radius'):
        field.equatorial_field(-1.0, PAPER)
    with pytest.raises(ValueError, match='position_eci'):
        field.field_eci(np.zeros(3), 0.0, model=PAPER)
    with pytest.raises(ValueError, match='inclination'):
        field.field_orbit_frame(0.0, RADIUS, ORBIT_RATE, np.nan)
    with pytest.raises(ValueError, match='moment'):
        field.DipoleModel(moment=0.0, tilt=0.1)
