"""The plant's sensors and coil duty cycle: parameters and the per-tick measurement (no rclpy
objects beyond parameter declaration). Models: ``gnc_core.attitude.sensors`` (magnetometer with
noise, bias and coil coupling; rate gyro with noise and bias) built by
``gnc_core.detumble.sampled.SensorConfig`` with the named noise streams of ``seed``, and the duty
cycle of ``gnc_core.detumble.sampled`` (coils off over [t_k - duty_off_s, t_k) before every
control instant t_k, so the magnetometer sample at t_k is taken with the coils off).

The plant measures once per tick (one draw of each stream per tick): with the clock step equal to
the control period this is the sequence ``gnc_core.detumble.simulate`` draws (one per control
instant), so the graph and the core give the same numbers for the same seed.
"""

from __future__ import annotations

import numpy as np

from gnc_core.detumble import sampled
from gnc_sim import lockstep
from gnc_sim.lockstep import ParameterError

from . import params


def declare(node, control_period_ns: int) -> dict:
    """Declare (on a Node) or read (from a dict) and validate the sensor and duty parameters."""
    def sigma(name, text):
        return lockstep.number(name, params.get(node, name, 0.0, text), minimum=0.0)

    mag_sigma = sigma('magnetometer_sigma_t', 'Magnetometer white noise, standard deviation per '
                      'axis [T] (0 = none); published as its covariance')
    mag_bias = lockstep.vector3('magnetometer_bias_t', params.get(
        node, 'magnetometer_bias_t', [0.0, 0.0, 0.0], 'Magnetometer constant bias, body axes [T]'))
    coupling = params.finite_list('magnetometer_coupling_t_per_am2', params.get(
        node, 'magnetometer_coupling_t_per_am2', [0.0] * 9,
        'Coil-to-magnetometer coupling C, 9 row-major entries [T per A m^2]: the measured field '
        'is b + C m_applied at the sample instant (0 = none)'), (9,))
    gyro_sigma = sigma('gyro_sigma_radps', 'Rate gyro white noise, standard deviation per axis '
                       '[rad/s] (0 = none); published as its covariance')
    gyro_bias = lockstep.vector3('gyro_bias_radps', params.get(
        node, 'gyro_bias_radps', [0.0, 0.0, 0.0], 'Rate gyro constant bias, body axes [rad/s]'))
    seed = lockstep.integer('seed', params.get(
        node, 'seed', 0, 'Seed of the sensor noise streams (magnetometer_noise, gyro_noise)'))
    if seed < 0:
        raise ParameterError('seed', f'must be an integer >= 0, got {seed!r}')
    duty_off = lockstep.number('duty_off_s', params.get(
        node, 'duty_off_s', 0.0,
        'Coils off for this long before each control instant (the magnetometer sample is taken '
        'with them off) [s]; 0 = no duty cycling; needs control_period_s > duty_off_s'),
        minimum=0.0)
    duty_off_ns = round(duty_off * lockstep.NS_PER_S)
    if duty_off > 0.0 and (control_period_ns <= 0 or duty_off_ns >= control_period_ns):
        raise ParameterError('duty_off_s', f'must be shorter than control_period_s '
                                           f'({control_period_ns / lockstep.NS_PER_S} s), got {duty_off!r}')
    config = sampled.SensorConfig(mag_sigma, mag_bias, tuple(coupling), gyro_sigma, gyro_bias)
    return dict(sensors=config, seed=seed, duty_off_ns=duty_off_ns)


class Instruments:
    """Magnetometer, gyro and coil duty cycle of one plant (times in integer ns)."""

    def __init__(self, config: sampled.SensorConfig, seed: int, control_period_ns: int,
                 duty_off_ns: int) -> None:
        self.config = config
        self.magnetometer, self.gyro = config.build(seed)
        self.period_ns, self.duty_off_ns = control_period_ns, duty_off_ns

    def measure(self, t_ns: int, field_body, omega_body, dipole_held) -> tuple[np.ndarray, np.ndarray]:
        """(b_meas [T], w_meas [rad/s]) at the tick t_ns; ``dipole_held`` the dipole the coils drove
        up to t_ns (its coupling counts unless the coils are off at t_ns)."""
        on = sampled.coils_on_at(t_ns, self.period_ns, self.duty_off_ns)
        field = self.magnetometer.measure(field_body, dipole_held if on else None)
        return field, self.gyro.measure(omega_body)

    def segments(self, t0_ns: int, t1_ns: int) -> list[tuple[int, int, bool]]:
        """[(start, end, coils on)] over the tick [t0_ns, t1_ns), cut at the switching instant."""
        if self.duty_off_ns <= 0:
            return [(t0_ns, t1_ns, True)]
        next_instant = (t0_ns // self.period_ns + 1) * self.period_ns
        return sampled.duty_split(t0_ns, t1_ns, next_instant, self.duty_off_ns)
