"""Sensor models (gnc_core.attitude.sensors) and their configuration with named noise streams
(gnc_core.detumble.sampled.SensorConfig); no ROS.

Truth: the measurement minus truth must be exactly bias + C m + sigma times the normals of the
named stream drawn independently here (numpy's Generator from the same SeedSequence); sample
statistics of many draws must match sigma and bias within a few standard errors.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from gnc_core.attitude import sensors
from gnc_core.detumble import sampled
from gnc_core.detumble.montecarlo import stream


def test_magnetometer_is_truth_plus_bias_coupling_and_the_named_streams_normals():
    coupling = np.arange(9.0).reshape(3, 3) * 1e-7
    config = sampled.SensorConfig(magnetometer_sigma_t=1e-7, magnetometer_bias_t=(1e-6, -2e-6, 3e-6),
                                  coupling_t_per_am2=tuple(coupling.reshape(-1)))
    magnetometer, _ = config.build(seed=11)
    field = np.array([[2e-5, -1e-5, 3e-5], [1e-5, 1e-5, -4e-5]])      # a batch of two
    dipole = np.array([[1.0, -2.0, 0.5], [0.0, 2.0, 2.0]])
    truth_normals = stream(11, 'magnetometer_noise').standard_normal((2, 2, 3))
    first = magnetometer.measure(field, dipole)
    second = magnetometer.measure(field)                                  # coils off
    expected_first = field + config.magnetometer_bias_t + dipole @ coupling.T + 1e-7 * truth_normals[0]
    expected_second = field + config.magnetometer_bias_t + 1e-7 * truth_normals[1]
    np.testing.assert_allclose(first, expected_first, rtol=0, atol=1e-20)   # round-off of ~1e-5 T
    np.testing.assert_allclose(second, expected_second, rtol=0, atol=1e-20)


def test_gyro_statistics_match_sigma_and_bias():
    """100,000 samples: mean within 5 standard errors of the bias, std within 2 % of sigma
    (the standard error of a sample std is sigma / sqrt(2 n) = 0.22 %)."""
    n, sigma, bias = 100_000, 1e-4, np.array([1e-4, -2e-4, 5e-5])
    gyro = sensors.RateGyro(sigma, bias, stream(3, 'gyro_noise'))
    omega = np.tile([0.1, -0.2, 0.3], (n, 1))
    error = gyro.measure(omega) - omega
    assert np.all(np.abs(error.mean(axis=0) - bias) < 5 * sigma / math.sqrt(n))
    np.testing.assert_allclose(error.std(axis=0, ddof=1), sigma, rtol=0.02)
    assert abs(np.corrcoef(error.T)[0, 1]) < 5 / math.sqrt(n)            # axes independent


def test_same_seed_same_numbers_and_streams_are_independent_of_each_other():
    config = sampled.SensorConfig(1e-7, (0.0, 0.0, 0.0), (0.0,) * 9, 1e-4, (0.0, 0.0, 0.0))
    a_mag, a_gyro = config.build(5)
    b_mag, b_gyro = config.build(5)
    field, omega = np.full(3, 2e-5), np.zeros(3)
    np.testing.assert_array_equal(a_mag.measure(field), b_mag.measure(field))
    # the gyro's stream does not depend on how many magnetometer samples were drawn
    b_mag.measure(field)
    np.testing.assert_array_equal(a_gyro.measure(omega), b_gyro.measure(omega))
    other_mag, _ = config.build(6)
    assert not np.array_equal(a_mag.measure(field), other_mag.measure(field))


def test_zero_sigma_still_draws_so_the_k_th_sample_uses_the_k_th_triple():
    quiet = sensors.Magnetometer(0.0, np.zeros(3), stream(1, 'magnetometer_noise'))
    noisy = sensors.Magnetometer(1e-7, np.zeros(3), stream(1, 'magnetometer_noise'))
    field = np.array([2e-5, 0.0, 0.0])
    assert np.array_equal(quiet.measure(field), field)
    noisy.measure(field)
    normals = stream(1, 'magnetometer_noise').standard_normal((2, 3))
    np.testing.assert_allclose(noisy.measure(field) - field, 1e-7 * normals[1], rtol=0, atol=1e-21)


def test_covariance_is_sigma_squared_on_the_diagonal():
    assert sensors.covariance_row_major(1e-7) == pytest.approx([1e-14, 0, 0, 0, 1e-14, 0, 0, 0, 1e-14],
                                                          rel=1e-15, abs=0)


@pytest.mark.parametrize('build, text', [
    (lambda: sensors.Magnetometer(-1e-7, np.zeros(3), None), 'magnetometer sigma_t must be >= 0'),
    (lambda: sensors.Magnetometer(math.nan, np.zeros(3), None), 'magnetometer sigma_t must be finite'),
    (lambda: sensors.Magnetometer(1e-7, [0.0, math.nan, 0.0], None), 'magnetometer bias_t must be finite'),
    (lambda: sensors.Magnetometer(1e-7, np.zeros(2), None), 'magnetometer bias_t'),
    (lambda: sensors.Magnetometer(1e-7, np.zeros(3), None, np.full((3, 3), math.inf)),
     'coupling_t_per_am2 must be finite'),
    (lambda: sensors.Magnetometer(1e-7, np.zeros(3), None, np.zeros((2, 2))), '3x3'),
    (lambda: sensors.RateGyro(-1e-4, np.zeros(3), None), 'gyro sigma_radps must be >= 0'),
    (lambda: sensors.RateGyro(1e-4, [math.inf, 0.0, 0.0], None), 'gyro bias_radps must be finite'),
    (lambda: sampled.SensorConfig(coupling_t_per_am2=(0.0,) * 8).build(0), '9 numbers'),
])
def test_bad_sensor_parameters_are_refused_naming_them(build, text):
    with pytest.raises(ValueError, match=text):
        build()
