"""Detumbling laws (8)/(14), (15), standard B-dot, gain (30) and saturation, against hand-derived closed forms."""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.attitude.rigid_body import magnetic_torque
from gnc_core.detumble import laws

ROUND_OFF = 1e-13  # relative: a few ulp through a cross product and a division


def random_rates_and_fields(n=300, seed=31):
    rng = np.random.default_rng(seed)
    omega = rng.normal(size=(n, 3))
    field = 3e-5 * rng.normal(size=(n, 3))
    return omega, field


def test_rate_feedback_torque_is_eq8():
    # (14) was derived from (8) with m perpendicular to b: m x b must equal -k (I - b_hat b_hat^T) w.
    omega, field = random_rates_and_fields()
    gain = 1.35e-3
    torque = magnetic_torque(laws.rate_feedback(omega, field, gain), field)
    b_hat = field / np.linalg.norm(field, axis=-1, keepdims=True)
    expected = -gain * (omega - b_hat * np.sum(b_hat * omega, axis=-1, keepdims=True))
    assert np.max(np.abs(torque - expected)) < ROUND_OFF * gain * np.max(np.abs(omega))


def test_rate_feedback_dipole_is_perpendicular_to_b_and_dissipates():
    # Closed forms: m . b = 0; |m| = k |w_perp| / |b|; power w . M = -k |w_perp|^2 <= 0 (Eq. (10)).
    omega, field = random_rates_and_fields(seed=32)
    gain = 1.35e-3
    m = laws.rate_feedback(omega, field, gain)
    norm_b = np.linalg.norm(field, axis=-1)
    b_hat = field / norm_b[:, None]
    omega_perp = omega - b_hat * np.sum(b_hat * omega, axis=-1, keepdims=True)
    assert np.max(np.abs(np.sum(m * b_hat, axis=-1))) < ROUND_OFF * np.max(np.linalg.norm(m, axis=-1))
    assert np.allclose(np.linalg.norm(m, axis=-1), gain * np.linalg.norm(omega_perp, axis=-1) / norm_b, rtol=ROUND_OFF)
    power = np.sum(omega * magnetic_torque(m, field), axis=-1)
    assert np.allclose(power, -gain * np.sum(omega_perp**2, axis=-1), rtol=1e-12, atol=0.0)


@pytest.mark.parametrize('mode', laws.SATURATION_MODES)
def test_saturated_rate_feedback_still_dissipates(mode):
    # Hand derivation: power = m_sat . (b x w) = -(|b|^2 / k) m_sat . m_unsat, and both saturation
    # modes keep every m_sat,i m_unsat,i >= 0, so the power stays <= 0 however hard the coils saturate.
    omega, field = random_rates_and_fields(seed=33)
    m, _ = laws.saturate(laws.rate_feedback(omega, field, 1.0), 2.0, mode)
    power = np.sum(omega * magnetic_torque(m, field), axis=-1)
    assert np.all(power <= 0.0)


def test_clip_saturation_properties():
    m = np.array([[3.0, -0.5, -7.0], [1.0, 1.9, -2.0], [0.0, 0.0, 0.0]])
    clipped, saturated = laws.saturate(m, 2.0, 'clip')
    assert np.array_equal(clipped, [[2.0, -0.5, -2.0], [1.0, 1.9, -2.0], [0.0, 0.0, 0.0]])
    assert np.array_equal(saturated, [[True, False, True], [False, False, False], [False, False, False]])
    # All three coils saturated: the sum |m_i| is 3 m_max = 6.0 A m^2, the paper's peak.
    assert np.sum(np.abs(laws.saturate([5.0, -4.0, 3.0], 2.0)[0])) == 6.0


def test_scale_saturation_keeps_direction_and_peak_axis_at_limit():
    rng = np.random.default_rng(34)
    m = 5.0 * rng.normal(size=(200, 3))
    scaled, saturated = laws.saturate(m, 2.0, 'scale')
    peak = np.max(np.abs(m), axis=-1)
    over = peak > 2.0
    assert np.allclose(np.max(np.abs(scaled[over]), axis=-1), 2.0, rtol=1e-15)
    assert np.max(np.abs(np.cross(scaled, m))) < 1e-13 * np.max(np.abs(m)) ** 2
    assert np.all(np.sum(scaled * m, axis=-1) >= 0.0)
    assert np.array_equal(scaled[~over], m[~over])
    assert np.array_equal(saturated, np.abs(m) > 2.0)


def test_both_bdot_laws_reduce_to_rate_feedback_in_an_inertially_fixed_field():
    # Hand derivation: for a field fixed in inertial space, db/dt in body axes = -w x b. Then
    # modified B-dot (15) = (14) exactly, and standard B-dot with K = k/|b_mean|^2 is (14) times
    # |b|^2 / |b_mean|^2.
    omega, field = random_rates_and_fields(seed=35)
    field_rate = -np.cross(omega, field)
    gain, mean_field = 1.35e-3, 2.5e-5
    reference = laws.rate_feedback(omega, field, gain)
    assert np.allclose(laws.modified_bdot(field, field_rate, gain), reference, rtol=1e-12, atol=1e-12 * np.max(np.abs(reference)))
    ratio = (np.sum(field**2, axis=-1) / mean_field**2)[:, None]
    standard = laws.bdot(field_rate, laws.bdot_gain(gain, mean_field))
    assert np.allclose(standard, ratio * reference, rtol=1e-12, atol=1e-12 * np.max(np.abs(reference)))


def test_modified_bdot_ignores_changes_of_field_magnitude():
    # A pure change of |b| (db/dt parallel to b) leaves b_hat fixed: (15) commands nothing, to
    # round-off of the scale k |db/dt| / |b|^2 (= 270 A m^2 here) a wrong formula would give.
    field = np.array([1e-5, -2e-5, 3e-5])
    scale = 1.0 * 0.01 / np.linalg.norm(field)
    assert np.max(np.abs(laws.modified_bdot(field, 0.01 * field, 1.0))) < ROUND_OFF * scale


def test_nominal_gain_eq30_for_table1():
    # Hand arithmetic for case B's numbers: Omega = 2 pi / 5855 s = 1.07314e-3 rad/s, J_min = 0.33,
    # xi_m = 65 deg (sin = 0.906308): 2 * 1.07314e-3 * 1.906308 * 0.33 = 1.35017e-3 kg m^2/s.
    assert laws.nominal_gain(2 * np.pi / 5855.0, 0.33, np.radians(65.0)) == pytest.approx(1.35017e-3, rel=2e-5)
    # Batched over a population of orbits.
    gains = laws.nominal_gain(2 * np.pi / 5855.0, 0.33, np.radians([0.0, 90.0]))
    assert np.allclose(gains, [2 * 2 * np.pi / 5855.0 * 0.33, 4 * 2 * np.pi / 5855.0 * 0.33])


def test_batch_equals_one_by_one():
    omega, field = random_rates_and_fields(n=5, seed=36)
    gains = np.array([1.0, 2.0, 3.0, 4.0, 5.0])
    batch = laws.rate_feedback(omega, field, gains)
    for i in range(5):
        assert np.array_equal(batch[i], laws.rate_feedback(omega[i], field[i], gains[i]))


@pytest.mark.parametrize(
    'call, name',
    [
        (lambda: laws.rate_feedback([0.1, 0.2, 0.3], [0.0, 0.0, 0.0], 1.0), 'field_body'),
        (lambda: laws.rate_feedback([np.nan, 0.2, 0.3], [1e-5, 0.0, 0.0], 1.0), 'omega_body'),
        (lambda: laws.rate_feedback([0.1, 0.2, 0.3], [1e-5, 0.0, 0.0], -1.0), 'gain'),
        (lambda: laws.saturate([np.nan, 0.0, 0.0], 2.0), 'dipole_body'),
        (lambda: laws.saturate([1.0, 0.0, 0.0], 0.0), 'max_dipole'),
        (lambda: laws.saturate([1.0, 0.0, 0.0], 2.0, 'round'), 'mode'),
        (lambda: laws.modified_bdot([1e-5, 0, 0], [np.inf, 0, 0], 1.0), 'field_rate_body'),
        (lambda: laws.bdot_gain(1.0, 0.0), 'mean_field'),
        (lambda: laws.nominal_gain(0.0, 0.33, 1.0), 'orbit_rate'),
        (lambda: laws.nominal_gain(1e-3, -0.33, 1.0), 'min_inertia'),
    ],
)
def test_bad_inputs_raise_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_safe_command_rejects_non_finite_commands_and_clips_the_rest():
    commands = np.array([[np.nan, 0.0, 1.0], [3.0, -1.0, 0.5], [0.1, np.inf, 0.0], [1.0, 1.0, 1.0]])
    dipole, rejected, saturated = laws.safe_command(commands, 2.0)
    assert np.array_equal(rejected, [True, False, True, False])
    assert np.array_equal(dipole, [[0.0, 0.0, 0.0], [2.0, -1.0, 0.5], [0.0, 0.0, 0.0], [1.0, 1.0, 1.0]])
    assert np.array_equal(saturated[1], [True, False, False]) and not saturated[[0, 2, 3]].any()
    assert np.all(np.isfinite(dipole))
