"""The NMPC paper's example (Section 5) and the reproduction of its Table 1 with eqs. (14)-(20) (SI inside).

Table 1 is kept in the paper's units (km, deg, s, km/s) and converted here, at the boundary; the
reproduction uses the paper's constant set (``PAPER``: mu = 398601.2 km^3/s^2). What the errata
(../shared/notes/paper-errata.md, "Section 3 and Table 1") found, and this module recomputes:

- the a, e, omega columns are a chain of tangent orbits within their printed rounding: each pair
  has one near-tangent point (a root of (14)); the radius gaps there vanish after moving the
  elements by less than two rounding half-widths (``rounding_adjustment``);
- the printed T_i come out only with omega left out of the mean anomaly (nu = theta); correct
  Kepler timing (nu = theta + omega) gives about 93, 1968, 2773, 918, 841 s;
- Delta v_1, Delta v_4, Delta v_5 agree within a few percent, Delta v_2 and Delta v_3 cannot be
  reached by vis-viva at any radius the two orbits share;
- with correct timing the servicer misses the target by about 1,357 km at t = 6391 s;
- orbit 2's perigee (6241.6 km) is about 137 km below the equatorial radius.

Conventions: see ``smooth`` (theta is the argument of latitude, nu = theta + omega_paper).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.optimize import minimize

from ..orbit import elements as el
from ..orbit.constants import PAPER, STANDARD, EarthConstants
from . import smooth
from .twobody import OrbitPlane, planar_state

KM = 1e3
DEG = np.pi / 180.0
EQUATORIAL_RADIUS_M = STANDARD.r_e  # 6378.137 km; the paper's 6371 km is the mean radius (errata)

# --- the example's geometry (Section 5), paper units -------------------------------------------------
INCLINATION_DEG = 5.0
RAAN_DEG = 10.0
SERVICER_KM_DEG = dict(a=7000.0, e=0.05, omega=10.0, theta=270.0)
TARGET_KM_DEG = dict(a=7500.0, e=0.0, omega=0.0, theta=0.0)

# --- Table 1 as printed: orbits 1..6 (a [km], e, omega [deg]); T_i [s] and |Delta v_i| [km/s], i = 1..5
TABLE1_A_KM = (7000.0, 6640.0, 6410.0, 7930.0, 6390.0, 7500.0)
TABLE1_E = (0.05, 0.06, 0.026, 0.174, 0.173, 0.0)
TABLE1_OMEGA_DEG = (10.0, -46.47, -37.41, 108.13, -175.8, 60.0)
TABLE1_T_S = (89.7, 1885.0, 2809.0, 1156.0, 451.3)
TABLE1_DV_KMS = (0.213, 0.255, 0.146, 0.812, 0.66)
TABLE1_TF_S = 6391.0

# --- Table 2 as printed (the paper's simulated NMPC trajectory, averaged elements): orbits 1..6; T_i [s]
# and |Delta v_i| [km/s], i = 1..5. Its T_i sum to 7266.3 s (t_N = 7266.4 s in the text); its sum |Delta v_i|
# exceeds Table 1's by 0.473 km/s (the text says 0.468).
TABLE2_A_KM = (7000.0, 6680.0, 6450.0, 6680.0, 7820.0, 7500.0)
TABLE2_E = (0.05, 0.051, 0.029, 0.0451, 0.121, 0.0)
TABLE2_OMEGA_DEG = (10.0, 67.03, -2.38, 186.93, -31.52, 60.0)
TABLE2_T_S = (89.7, 1885.0, 2809.0, 1156.0, 1326.6)
TABLE2_DV_KMS = (0.216, 0.300, 0.530, 0.661, 0.852)
TABLE2_TN_S = 7266.4
TABLE2_OVERHEAD_TEXT_KMS = 0.468        # Sec. 5: "greater ... for 0.468 km/sec"
TABLE2_FINAL_DISTANCE_KM = (3.0, 5.0)   # Sec. 5: "almost 4 km ... in the range [3,5] km"
# Rounding half-widths of the printed columns (a to 10 km: all four transfer values are multiples of 10;
# e to its printed decimals; omega to its printed decimals). Orbits 1 and 6 are given data, not rounded.
TABLE1_A_HALF_WIDTH_KM = (0.0, 5.0, 5.0, 5.0, 5.0, 0.0)
TABLE1_E_HALF_WIDTH = (0.0, 0.005, 0.0005, 0.0005, 0.0005, 0.0)
TABLE1_OMEGA_HALF_WIDTH_DEG = (0.0, 0.005, 0.005, 0.005, 0.05, 0.0)


def example_plane() -> OrbitPlane:
    """The example's orbit plane: i = 5 deg, Omega = 10 deg."""
    return OrbitPlane.from_angles(INCLINATION_DEG * DEG, RAAN_DEG * DEG)


def example_states(constants: EarthConstants = STANDARD, convention: str = 'literal'):
    """ECI states (servicer, target) (6,), (6,) [m, m/s] at t = 0 of the example of Section 5.

    theta_S(0) = 270 deg and theta_T(0) = 0 are arguments of latitude. ``convention``: 'literal'
    (default; the paper's omega_S = 10 deg under nu = theta + omega, so the classical argument of
    perigee is -10 deg and nu_S(0) = 280 deg: the reading under which Table 1 is a tangent chain) or
    'standard' (classical argument of perigee +10 deg, nu_S(0) = 260 deg).
    """
    if convention not in ('literal', 'standard'):
        raise ValueError(f"convention must be 'literal' or 'standard', got {convention!r}")
    sign = -1.0 if convention == 'literal' else 1.0
    plane = example_plane()
    s, t = SERVICER_KM_DEG, TARGET_KM_DEG
    servicer = planar_state(s['a'] * KM, s['e'], sign * s['omega'] * DEG, s['theta'] * DEG, constants.mu)
    target = planar_state(t['a'] * KM, t['e'], 0.0, t['theta'] * DEG, constants.mu)
    return plane.to_eci(servicer), plane.to_eci(target)


@dataclasses.dataclass(frozen=True)
class Table1Orbits:
    """Table 1's orbits 1..6 in SI: a [m], e [-], omega [rad] (the paper's omega), each (6,)."""

    a: np.ndarray
    e: np.ndarray
    omega: np.ndarray

    @classmethod
    def printed(cls):
        return cls(np.array(TABLE1_A_KM) * KM, np.array(TABLE1_E), np.array(TABLE1_OMEGA_DEG) * DEG)

    def pair(self, i):
        """(a_i, e_i, w_i, a_j, e_j, w_j) of orbit i (0-based) and the next one."""
        return self.a[i], self.e[i], self.omega[i], self.a[i + 1], self.e[i + 1], self.omega[i + 1]


def near_tangent_points(orbits: Table1Orbits = None):
    """theta_i [rad] (5,) of each impulse: the root of (14) with the smaller radius gap |f_i2|, and
    the radius gaps |r_i - r_{i+1}| there [m] (5,) from (18)."""
    orbits = orbits or Table1Orbits.printed()
    thetas, gaps = [], []
    for i in range(5):
        a_i, e_i, w_i, a_j, e_j, w_j = orbits.pair(i)
        roots = smooth.flight_path_roots(e_i, w_i, e_j, w_j)
        radius_gap = np.abs(smooth.impulse_radius(a_i, e_i, w_i, roots) - smooth.impulse_radius(a_j, e_j, w_j, roots))
        best = int(np.nanargmin(radius_gap))
        thetas.append(roots[best])
        gaps.append(radius_gap[best])
    return np.array(thetas), np.array(gaps)


def impulse_times(omega_in_anomaly=True, orbits: Table1Orbits = None, constants: EarthConstants = PAPER):
    """T_i [s] (5,) of eq. (20) from theta_0 = theta_S(0) through the near-tangent points, and t_f [s]."""
    orbits = orbits or Table1Orbits.printed()
    thetas, _ = near_tangent_points(orbits)
    return smooth.coast_times(constants.mu, orbits.a[:5], orbits.e[:5], orbits.omega[:5],
                              SERVICER_KM_DEG['theta'] * DEG, thetas, omega_in_anomaly)


def delta_v(orbits: Table1Orbits = None, constants: EarthConstants = PAPER):
    """Signed Delta v_i of eq. (17) [m/s] (5,) at the near-tangent points (r_i from (18) on orbit i)."""
    orbits = orbits or Table1Orbits.printed()
    thetas, _ = near_tangent_points(orbits)
    radius = smooth.impulse_radius(orbits.a[:5], orbits.e[:5], orbits.omega[:5], thetas)
    return smooth.velocity_change(constants.mu, radius, orbits.a[:5], orbits.a[1:])


def shared_radius_delta_v_range(orbits: Table1Orbits = None, constants: EarthConstants = PAPER, samples=2001):
    """Range [min, max] of |Delta v| [m/s] (5, 2) by vis-viva at every radius both orbits of a pair reach.

    A tangent impulse happens at a radius on both orbits, so the printed |Delta v_i| must lie in this range.
    """
    orbits = orbits or Table1Orbits.printed()
    out = []
    for i in range(5):
        low = max(orbits.a[i] * (1 - orbits.e[i]), orbits.a[i + 1] * (1 - orbits.e[i + 1]))
        high = min(orbits.a[i] * (1 + orbits.e[i]), orbits.a[i + 1] * (1 + orbits.e[i + 1]))
        radius = np.linspace(low, high, samples)
        dv = np.abs(smooth.velocity_change(constants.mu, radius, orbits.a[i], orbits.a[i + 1]))
        out.append([dv.min(), dv.max()])
    return np.array(out)


def perigee_radii(orbits: Table1Orbits = None):
    """a (1 - e) [m] (6,) of Table 1's orbits."""
    orbits = orbits or Table1Orbits.printed()
    return orbits.a * (1 - orbits.e)


# SLSQP's iteration count depends on the machine's floating-point kernels (OpenBLAS picks them by
# CPU): under 200 on the machines the suite passed on before, 220 on an AMD EPYC, where 200 stopped it with the answer
# already converged (constraints 7e-12, objective equal to 1e-11). The limit only guards against a
# runaway, so it is set far above both.
SLSQP_MAX_ITERATIONS = 1000


def rounding_adjustment(orbits: Table1Orbits = None):
    """Smallest change of the rounded columns (orbits 2-5: a, e, omega) that makes every pair exactly tangent.

    Minimises sum((delta / half_width)^2) subject to (14) = (15) = 0 at one theta per pair (SLSQP).
    Returns (adjusted Table1Orbits, thetas [rad] (5,), scaled shifts delta / half_width (4, 3)).
    """
    orbits = orbits or Table1Orbits.printed()
    half_widths = np.stack([np.array(TABLE1_A_HALF_WIDTH_KM) * KM, np.array(TABLE1_E_HALF_WIDTH),
                            np.array(TABLE1_OMEGA_HALF_WIDTH_DEG) * DEG], axis=-1)[1:5]   # (4, 3)
    theta0, _ = near_tangent_points(orbits)

    def unpack(z):
        shifts = z[:12].reshape(4, 3) * half_widths
        a, e, w = orbits.a.copy(), orbits.e.copy(), orbits.omega.copy()
        a[1:5] += shifts[:, 0]
        e[1:5] += shifts[:, 1]
        w[1:5] += shifts[:, 2]
        return Table1Orbits(a, e, w), theta0 + z[12:]

    def residuals(z):
        adjusted, thetas = unpack(z)
        out = []
        for i in range(5):
            f1, f2 = smooth.tangency_residuals(*adjusted.pair(i), thetas[i])
            out += [f1 * 1e3, f2 / KM]   # both O(1) per km of radius gap
        return np.array(out)

    result = minimize(lambda z: float(np.sum(z[:12] ** 2)), np.zeros(17), jac=lambda z: np.r_[2 * z[:12], np.zeros(5)],
                      constraints=[dict(type='eq', fun=residuals)], method='SLSQP',
                      options=dict(maxiter=SLSQP_MAX_ITERATIONS, ftol=1e-12))
    if not result.success:
        raise RuntimeError(f'rounding_adjustment: SLSQP failed: {result.message}')
    adjusted, thetas = unpack(result.x)
    return adjusted, el.wrap_to_2pi(thetas), result.x[:12].reshape(4, 3)


def _planar_position(a, e, omega, mean_anom):
    """Polar position (r [m], theta [rad]) at mean anomaly M on orbit (a, e, omega_paper): nu = theta + omega."""
    nu = el.true_from_mean_anomaly(mean_anom, e)
    return a * (1 - e * e) / (1 + e * np.cos(nu)), nu - omega


def servicer_target_distance(t, omega_in_anomaly=True, orbits: Table1Orbits = None,
                             constants: EarthConstants = PAPER):
    """Distance [m] between the servicer flying Table 1 (switching orbits at the near-tangent points
    at the times of (20) in the given convention) and the target, at times t [s] (any shape).

    Each arc is exact Kepler motion on the printed orbit; at an impulse the servicer moves to the
    next orbit at the same theta (the position jumps by the 0.2-6.6 km radius gap). With correct
    timing (default) this is the physical miss of the printed reference; omega_in_anomaly=False is
    the paper's evident model (each orbit timed as if its perigee were at theta = 0), in which (16) holds.
    """
    orbits = orbits or Table1Orbits.printed()
    mu = constants.mu
    thetas, _ = near_tangent_points(orbits)
    coast, _ = impulse_times(omega_in_anomaly, orbits, constants)
    starts = np.concatenate([[0.0], np.cumsum(coast)])              # start time of orbit k = 1..6
    theta_start = np.concatenate([[SERVICER_KM_DEG['theta'] * DEG], thetas])
    # The omega-less model places each orbit's perigee at theta = 0 for timing and position alike.
    omega = orbits.omega if omega_in_anomaly else np.zeros(6)
    m_start = smooth.mean_anomaly(theta_start, orbits.e, omega)   # Kepler phase at the start of each orbit
    t = np.asarray(t, dtype=float)
    k = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, 5)
    n = np.sqrt(mu / orbits.a ** 3)
    r_s, th_s = _planar_position(orbits.a[k], orbits.e[k], omega[k], m_start[k] + n[k] * (t - starts[k]))
    target = TARGET_KM_DEG
    n_t = np.sqrt(mu / (target['a'] * KM) ** 3)
    th_t = target['theta'] * DEG + n_t * t                           # circular target: theta grows at n_T
    return np.abs(r_s * np.exp(1j * th_s) - target['a'] * KM * np.exp(1j * th_t))


def chasing_residuals(orbits: Table1Orbits = None, constants: EarthConstants = PAPER):
    """f_3 of (16) [rad] for Table 1 with correct and with omega-less timing: dict {True: ..., False: ...}."""
    orbits = orbits or Table1Orbits.printed()
    thetas, _ = near_tangent_points(orbits)
    out = {}
    for flag in (True, False):
        out[flag] = smooth.chasing_residual(constants.mu, orbits.a[:5], orbits.e[:5], orbits.omega[:5],
                                            SERVICER_KM_DEG['theta'] * DEG, thetas, orbits.a[5], orbits.e[5],
                                            orbits.omega[5], TARGET_KM_DEG['theta'] * DEG, flag)
    return out


def flown_impulses(constants: EarthConstants = PAPER):
    """Table 1 as a plant would fly it: impulse times [s] (5,) from correct Kepler timing (20), signed
    tangential Delta v [m/s] (5,) from (17) at the near-tangent points. Used to show its refusal."""
    times, _ = impulse_times(True, constants=constants)
    return np.cumsum(times), delta_v(constants=constants)


def reproduction(constants: EarthConstants = PAPER) -> dict:
    """Every Table 1 comparison in one dict (SI): printed vs recomputed columns, gaps, adjustment, miss."""
    orbits = Table1Orbits.printed()
    thetas, gaps = near_tangent_points(orbits)
    t_correct, tf_correct = impulse_times(True, orbits, constants)
    t_paper, tf_paper = impulse_times(False, orbits, constants)
    adjusted, adjusted_thetas, shifts = rounding_adjustment(orbits)
    coast = np.cumsum(t_correct)
    return dict(
        theta=thetas, radius_gap=gaps,
        times_correct=t_correct, tf_correct=tf_correct, times_omega_less=t_paper, tf_omega_less=tf_paper,
        times_printed=np.array(TABLE1_T_S), tf_printed=TABLE1_TF_S,
        delta_v=delta_v(orbits, constants), delta_v_printed=np.array(TABLE1_DV_KMS) * KM,
        delta_v_shared_range=shared_radius_delta_v_range(orbits, constants),
        perigee=perigee_radii(orbits), equatorial_radius=EQUATORIAL_RADIUS_M,
        adjusted=adjusted, adjusted_theta=adjusted_thetas, adjustment_in_half_widths=shifts,
        miss_at_printed_tf=float(servicer_target_distance(TABLE1_TF_S, True, orbits, constants)),
        miss_at_own_final_impulse=float(servicer_target_distance(coast[-1] - 1e-9, True, orbits, constants)),
        miss_omega_less_at_its_tf=float(servicer_target_distance(tf_paper, False, orbits, constants)),
        chasing_residual=chasing_residuals(orbits, constants),
    )
