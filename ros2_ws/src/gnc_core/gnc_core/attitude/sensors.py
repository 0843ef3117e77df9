"""Attitude sensors of a small spacecraft: a three-axis magnetometer and a rate gyro, vectorised
over a batch (leading axes), each drawing its white noise from its own ``numpy.random.Generator``.

- Magnetometer (body axes, T): ``b_meas = b_B + C m_applied + bias + sigma n``, with the
  geomagnetic field b_B, the coil-to-magnetometer coupling C (3x3, T per A m^2; default zero)
  times the dipole the coils apply at the sample instant, a constant body-frame bias (T) and
  white noise of standard deviation ``sigma`` (T) per axis, n ~ N(0, I_3), one draw per sample.
- Rate gyro (body axes, rad/s): ``w_meas = w_B + bias + sigma n`` (absolute rate, constant bias,
  white noise per axis per sample).

Every sample draws its three normals even when sigma is 0, so the k-th sample always uses the
k-th triple of its stream (a run with and without noise see the same draws, scaled). The caller
owns the generators and names them (``gnc_core.detumble.sampled.build_sensors`` uses the named
streams of ``gnc_core.detumble.streams.stream``).

The covariance a driver would publish is ``sigma^2 I_3`` (the white part; the bias is a
constant error, not in the covariance): :func:`covariance_row_major`.
"""

from __future__ import annotations

import numpy as np

from .checks import finite_array, nonnegative_array


def _sigma(name: str, value) -> float:
    array = nonnegative_array(name, value)
    if array.ndim != 0:
        raise ValueError(f'{name} must be one number (the same sigma on every axis), got {value!r}')
    return float(array)


class Magnetometer:
    """Three-axis magnetometer: ``sigma_t`` (T, per axis), ``bias_t`` (3,) T in body axes,
    ``coupling_t_per_am2`` (3, 3) T per A m^2 (field of the coils at the sensor per unit dipole,
    body axes), ``rng`` the noise stream."""

    def __init__(self, sigma_t, bias_t, rng: np.random.Generator, coupling_t_per_am2=None) -> None:
        self.sigma = _sigma('magnetometer sigma_t', sigma_t)
        self.bias = finite_array('magnetometer bias_t', bias_t, last_dim=3)
        if self.bias.shape != (3,):
            raise ValueError(f'magnetometer bias_t must be 3 numbers (T, body), got shape {self.bias.shape}')
        coupling = np.zeros((3, 3)) if coupling_t_per_am2 is None else coupling_t_per_am2
        self.coupling = finite_array('magnetometer coupling_t_per_am2', coupling)
        if self.coupling.shape != (3, 3):
            raise ValueError('magnetometer coupling_t_per_am2 must be a 3x3 matrix (T per A m^2), '
                             f'got shape {self.coupling.shape}')
        self.rng = rng

    def measure(self, field_body, dipole_applied=None) -> np.ndarray:
        """b_meas (..., 3) T from the true field b_B (..., 3) T and the dipole the coils apply at
        the sample instant (..., 3) A m^2 (None: coils off)."""
        field = np.asarray(field_body, dtype=float)
        noise = self.rng.standard_normal(field.shape)
        out = field + self.bias + self.sigma * noise
        if dipole_applied is not None:
            out = out + np.einsum('ij,...j->...i', self.coupling, np.asarray(dipole_applied, dtype=float))
        return out


class RateGyro:
    """Rate gyro: ``sigma_radps`` (rad/s, per axis), ``bias_radps`` (3,) rad/s in body axes,
    ``rng`` the noise stream."""

    def __init__(self, sigma_radps, bias_radps, rng: np.random.Generator) -> None:
        self.sigma = _sigma('gyro sigma_radps', sigma_radps)
        self.bias = finite_array('gyro bias_radps', bias_radps, last_dim=3)
        if self.bias.shape != (3,):
            raise ValueError(f'gyro bias_radps must be 3 numbers (rad/s, body), got shape {self.bias.shape}')
        self.rng = rng

    def measure(self, omega_body) -> np.ndarray:
        """w_meas (..., 3) rad/s from the true absolute body rate (..., 3) rad/s."""
        omega = np.asarray(omega_body, dtype=float)
        return omega + self.bias + self.sigma * self.rng.standard_normal(omega.shape)


def covariance_row_major(sigma: float) -> list[float]:
    """The 9 row-major entries of sigma^2 I_3 (a sensor_msgs covariance field)."""
    variance = float(sigma) ** 2
    return [variance if i % 4 == 0 else 0.0 for i in range(9)]
