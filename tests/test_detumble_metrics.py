"""Detumbling metrics on synthetic histories whose answers are known in closed form."""

from __future__ import annotations

import numpy as np
import pytest

from gnc_core.detumble import metrics

PERIOD = 5855.0  # s


def test_t95_and_tf_of_an_exponential_decay():
    # |w| = w0 exp(-t / tau): t_95 = tau ln 20, t_F = tau ln(w0 / 1e-4). Linear interpolation of a
    # convex curve sampled every dt errs by at most dt^2 / (8 tau) in time: dt = tau / 1000 gives
    # 1.25e-7 tau; tolerance 1e-6 tau.
    tau, w0 = 1500.0, 1.0
    t = np.linspace(0.0, 20 * tau, 20001)
    rate = w0 * np.exp(-t / tau)
    assert metrics.reduction_time(t, rate, PERIOD) == pytest.approx(tau * np.log(20.0) / PERIOD, abs=1e-6 * tau / PERIOD)
    assert metrics.rest_time(t, rate, PERIOD) == pytest.approx(tau * np.log(w0 / 1e-4) / PERIOD, abs=1e-6 * tau / PERIOD)


def test_linear_decay_is_exact_and_batched():
    # |w| = w0 (1 - t / T1): linear interpolation is exact, t_95 = 0.95 T1 whatever w0.
    t = np.linspace(0.0, 10000.0, 101)
    w0 = np.array([[1.0], [0.5]])
    rate = np.clip(w0 * (1 - t / 8000.0), 0.0, None)
    assert np.allclose(metrics.reduction_time(t, rate, PERIOD), 0.95 * 8000.0 / PERIOD, rtol=1e-14)
    assert np.allclose(metrics.rest_time(t, rate, PERIOD), (1 - 1e-4 / w0[:, 0]) * 8000.0 / PERIOD, rtol=1e-14)


def test_first_and_persistent_crossings_differ_for_a_rebound():
    t = np.array([0.0, 1.0, 2.0, 3.0, 4.0])
    signal = np.array([1.0, 0.0, 1.0, 0.5, 0.0])
    assert metrics.crossing_time(t, signal, 0.5) == pytest.approx(0.5)
    assert metrics.crossing_time(t, signal, 0.5, persistent=True) == pytest.approx(3.0)
    assert metrics.crossing_time(t, signal, 0.25, persistent=True) == pytest.approx(3.5)
    # Never reached, or ends above: NaN.
    assert np.isnan(metrics.crossing_time(t, signal + 2.0, 0.5))
    assert np.isnan(metrics.crossing_time(t, signal[::-1], 0.25, persistent=True))
    # Already below at the start: the start time.
    assert metrics.crossing_time(t, signal * 0.1, 0.5) == 0.0


def test_energy_index_of_saturated_and_sinusoidal_commands():
    # Three coils saturated at 2 A m^2 for 1000 s, then off: E = 6 * 1000 A m^2 s, and E up to
    # t_end = 400 s is 2400 (zoh, exact).
    t = np.arange(0.0, 2001.0, 1.0)
    dipole = np.where((t < 1000.0)[:, None], np.array([2.0, -2.0, 2.0]), 0.0)
    assert metrics.energy_index(t, dipole) == pytest.approx(6000.0, rel=1e-14)
    assert metrics.energy_index(t, dipole, t_end=400.0) == pytest.approx(2400.0, rel=1e-14)
    assert metrics.energy_index(t, dipole, t_end=400.5) == pytest.approx(2403.0, rel=1e-14)
    assert np.isnan(metrics.energy_index(t, dipole, t_end=np.nan))
    # m_i = A sin(2 pi t / P + phi_i): int_0^P |A sin| = 2 A P / pi per axis. Trapezoid with P/2000
    # spacing: error ~ (h^2 / 12) * (kinks) ~ 1e-6 relative; tolerance 1e-5.
    period = 100.0
    t = np.linspace(0.0, period, 2001)
    dipole = 1.5 * np.sin(2 * np.pi * t[:, None] / period + np.array([0.0, 1.0, 2.0]))
    assert metrics.energy_index(t, dipole, hold='linear') == pytest.approx(3 * 2 * 1.5 * period / np.pi, rel=1e-5)


def test_peak_dipole_sum_and_rate_norm():
    dipole = np.array([[[2.0, -2.0, 2.0], [1.0, 0.0, 0.0]], [[0.5, 0.5, 0.0], [0.0, -1.0, 0.2]]])
    assert np.allclose(metrics.peak_dipole_sum(dipole), [6.0, 1.2])
    assert np.allclose(metrics.rate_norm([[3.0, 4.0, 0.0]]), [5.0])


def test_rate_field_angle():
    omega = np.array([[1.0, 0, 0], [1.0, 0, 0], [1.0, 0, 0], [1.0, 1.0, 0], [0.0, 0, 0]])
    field = np.array([[2e-5, 0, 0], [-2e-5, 0, 0], [0, 3e-5, 0], [1e-5, 0, 0], [1e-5, 0, 0]])
    alpha = metrics.rate_field_angle(omega, field)
    assert np.allclose(alpha[:4], [0.0, np.pi, np.pi / 2, np.pi / 4], atol=1e-15)
    assert np.isnan(alpha[4])


@pytest.mark.parametrize(
    'call, name',
    [
        (lambda: metrics.crossing_time([0.0, 0.0], [1.0, 0.5], 0.1), 't'),
        (lambda: metrics.crossing_time([0.0, 1.0], [1.0, np.nan], 0.1), 'signal'),
        (lambda: metrics.crossing_time([0.0, 1.0, 2.0], [1.0, 0.5], 0.1), 'signal'),
        (lambda: metrics.reduction_time([0.0, 1.0], [1.0, 0.5], 0.0), 'orbit_period'),
        (lambda: metrics.energy_index([0.0, 1.0], np.zeros((2, 3)), hold='cubic'), 'hold'),
        (lambda: metrics.rate_norm([[np.nan, 0.0, 0.0]]), 'omega_body'),
    ],
)
def test_bad_inputs_raise_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()
