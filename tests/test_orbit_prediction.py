"""Two-body prediction of the orbit between an orbit plant's samples (no ROS).

``gnc_core.orbit.kepler.kepler_propagate`` against a numerical integration of the same two-body
problem, and ``SpacecraftPlant.advance_on_orbit`` (the attitude plant's orbit between 1 s orbit
states) against the plant fed a J2 orbit state at every 0.2 s tick.
"""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.attitude import field as geomag
from gnc_core.attitude.plant import EARTH_RADIUS_M, OrbitConfig, SpacecraftPlant
from gnc_core.orbit import cowell, kepler
from gnc_core.orbit import elements as el
from gnc_core.orbit.constants import STANDARD, EarthConstants

NS = 1_000_000_000
TWO_BODY = EarthConstants(mu=STANDARD.mu, r_e=STANDARD.r_e, j2=0.0, name='two-body')
RADIUS = EARTH_RADIUS_M + 650.0e3


def leo_state(eccentricity: float = 0.0) -> np.ndarray:
    """A 650 km perigee orbit at i = 65 deg, away from the node (ECI, m and m/s)."""
    a = RADIUS / (1.0 - eccentricity)
    return el.classical_to_cartesian(np.array([a, eccentricity, np.radians(65.0), 0.3, 0.7, 1.1]),
                                     STANDARD.mu)


@pytest.mark.parametrize('eccentricity', [0.0, 0.01, 0.3])
@pytest.mark.parametrize('dt', [0.2, 1.0, 600.0])
def test_kepler_matches_a_numerical_two_body_integration(eccentricity, dt):
    rv0 = leo_state(eccentricity)
    truth = cowell.propagate_dop853(rv0, np.array([0.0, dt]), TWO_BODY, rtol=1e-13,
                                    atol_position=1e-9)[-1]
    predicted = kepler.kepler_propagate(rv0, dt, STANDARD.mu)
    # DOP853 at rtol 1e-13 is good to ~1e-6 m over 600 s; a wrong mean motion or f/g error would
    # be metres (n dt enters linearly: a 1e-9 relative error in n is 7 mm at 600 s)
    assert np.max(np.abs(predicted[:3] - truth[:3])) < 1e-5
    assert np.max(np.abs(predicted[3:] - truth[3:])) < 1e-8
    fast = kepler.kepler_propagate_fast(rv0[None], np.array([dt]), STANDARD.mu)[0]
    assert np.max(np.abs(fast[:3] - truth[:3])) < 1e-5
    # the attitude plant's path: the elements once per orbit-plant sample, then advanced per tick
    cached = kepler.kepler_propagate_elements(kepler.kepler_elements(rv0, STANDARD.mu), dt, STANDARD.mu)
    assert np.array_equal(cached, predicted)


def test_the_guidance_uses_the_same_kepler_function():
    from gnc_core.guidance import twobody
    assert twobody.kepler_propagate is kepler.kepler_propagate
    assert twobody.kepler_propagate_fast is kepler.kepler_propagate_fast


def j2_bound_m(rv, dt: float) -> float:
    """|a_J2| dt^2 / 2 (m): what two-body prediction leaves out over dt (s) under J2."""
    acc = cowell.j2_acceleration(rv[:3], STANDARD, include_point_mass=False)
    return 0.5 * float(np.linalg.norm(acc)) * dt * dt


def test_plant_prediction_error_under_j2_is_the_neglected_j2_acceleration():
    """Over the 0.2-0.8 s between 1 s orbit states the prediction misses J2 by millimetres."""
    rv0 = leo_state()
    plant = SpacecraftPlant([0.33, 0.37, 0.35], [0.1, 0.0, 0.0], [0, 0, 0, 1], case_b_orbit())
    plant.start(0)
    plant.set_orbit_sample(0, rv0[:3], rv0[3:])
    times = np.array([0.0, 0.2, 0.4, 0.6, 0.8, 1.0])
    truth = cowell.propagate_dop853(rv0, times, STANDARD, rtol=1e-13, atol_position=1e-9)
    for t, rv in zip(times[1:], truth[1:]):
        r, _ = plant.predict_orbit(round(t * NS))
        error = float(np.linalg.norm(r - rv[:3]))
        bound = j2_bound_m(rv0, t)
        assert 0.5 * bound < error < 1.05 * bound, (t, error, bound)
    assert j2_bound_m(rv0, 0.8) < 8e-3                   # the largest gap between 1 s samples


def case_b_orbit() -> OrbitConfig:
    return OrbitConfig(radius_m=RADIUS, period_s=5855.0, inclination_rad=np.radians(65.0),
                       raan_rad=0.0, beta_m_rad=0.0, arg_lat0_rad=0.0,
                       model=geomag.DipoleModel(7.8379e15, np.radians(11.44), 7.292115e-05))


def test_attitude_with_1s_orbit_states_matches_the_plant_fed_every_tick():
    """Case B's spacecraft under a fixed dipole for 200 s, orbit from a J2 truth: fed at every
    0.2 s tick vs at 1 s with two-body prediction between. Position errors <= 8 mm give field
    errors of 3 dr/r |b| <= 2e-13 T (torque <= 2e-13 N m, i.e. omega <= 2e-13 * 200 / 0.33 =
    1e-10 rad/s) and an orbit-frame rate error <= |a_J2| 0.8 s / v <= 2.5e-6 relative (3e-9
    rad/s), which the quaternion integrates over each gap to <= 1.2e-9 rad before the next orbit
    state re-anchors it: <= 2.4e-7 over 200 gaps of one sign. Tolerance 3e-7 (measured 4e-10:
    the tangential J2 component that changes |r x v| mostly cancels)."""
    rv0 = leo_state()
    times = np.arange(0, 1001) * 0.2
    truth = cowell.propagate_dop853(rv0, times, STANDARD, rtol=1e-13, atol_position=1e-9)
    every, sparse = (SpacecraftPlant([0.33, 0.37, 0.35], [0.604, -0.760, -0.384],
                                     [-0.062, 0.925, -0.007, 0.375], case_b_orbit())
                     for _ in range(2))
    dipole = [0.8, -0.5, 0.3]
    for plant in (every, sparse):
        plant.start(0)
        plant.set_orbit_sample(0, truth[0, :3], truth[0, 3:])
    worst = 0.0
    for k in range(1, len(times)):
        t_ns = k * 200_000_000
        every.advance_on_orbit(t_ns, dipole, measured=(truth[k, :3], truth[k, 3:]))
        sample = (truth[k, :3], truth[k, 3:]) if t_ns % NS == 0 else None
        sparse.advance_on_orbit(t_ns, dipole, measured=sample)
        worst = max(worst, float(np.max(np.abs(every.state - sparse.state))))
        if sample is not None:                           # anchored again on the orbit plant's
            assert np.array_equal(sparse.orbit_measured[1], truth[k, :3])
    assert 0.0 < worst < 3e-7, worst
    assert np.linalg.norm(every.omega) > 0.1             # still tumbling: the test means something
