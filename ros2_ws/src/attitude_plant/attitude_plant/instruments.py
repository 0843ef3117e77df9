"""The plant's sensors and coil duty cycle: the per-tick measurement (no rclpy; the parameters are
``gnc_sim.attitude_plant_params.declare_instruments``). Models: ``gnc_core.attitude.sensors`` (magnetometer with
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
