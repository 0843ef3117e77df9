"""The discrete (sampled) detumbling controller, shared by :func:`gnc_core.detumble.simulate.simulate`
and the ``detumble_ctrl`` node (one implementation): what a flight computer does at each control
instant t_k = k T, from the measurements it has, with the command held (zero-order hold) until
t_k+1. Batched over leading axes; body axes; SI units.

- :class:`SampledLaw`: the laws of :mod:`gnc_core.detumble.laws` (rate feedback (14), standard
  B-dot, modified B-dot (15)), then per-coil saturation. The B-dot laws use the backward difference
  of the field samples at the control instants,
  ``db/dt(t_k) ~ (b_k - b_j) / (t_k - t_j)`` with b_j the previous sample taken (t_j = t_k - T in
  the core; in the node the last *valid* control-instant sample). First-sample rule: no previous
  sample, no derivative: zero dipole (also when t_k <= t_j). The difference is the exact
  derivative at t_k - T/2, so it lags the exact db/dt(t_k) by half a period: its error is
  ``|d2b/dt2| T / 2 + O(T^2)`` (a test checks this bound).
- :class:`SensorConfig`: magnetometer (noise, bias, coil coupling) and rate gyro (noise, bias) of
  :mod:`gnc_core.attitude.sensors`, their noise from the named streams ``magnetometer_noise`` and
  ``gyro_noise`` of a seed (:func:`gnc_core.detumble.streams.stream`), one draw of each per
  sample (per control instant in the core, per tick in the plant node: the same numbers when the
  clock step equals the control period).
- Duty cycling: the coils are off over ``[t_k - duty_off, t_k)`` before every control instant, so
  the magnetometer sample at t_k is taken with the coils off (no coupling term). :func:`duty_split`
  cuts an integration interval at the switching instant; :func:`coils_on_at` says whether the
  coils drive at a sample instant.
- :func:`is_control_instant`: whether a state stamped t [ns] falls on a control instant t_k = k T
  (the rule the plant and controller nodes share).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..attitude import sensors
from ..attitude.checks import finite_array
from . import laws
from .streams import stream

LAWS = ('rate', 'bdot', 'modified_bdot')
STREAMS = ('magnetometer_noise', 'gyro_noise')


class SampledLaw:
    """One controller's law with its memory (the previous field sample, for the B-dot laws).

    ``law`` in :data:`LAWS`; ``gain`` k_w (N m s) and ``bdot_gain`` K (A m^2 s/T, standard B-dot
    only), scalars or per batch member; ``max_dipole`` (A m^2) and ``saturation`` as in
    :func:`gnc_core.detumble.laws.saturate`.
    """

    def __init__(self, law: str, gain, bdot_gain, max_dipole: float, saturation: str) -> None:
        if law not in LAWS:
            raise ValueError(f'law must be one of {LAWS}, got {law!r}')
        self.law, self.gain, self.bdot_gain = law, gain, bdot_gain
        self.max_dipole, self.saturation = max_dipole, saturation
        self.previous: tuple[float, np.ndarray] | None = None   # (t [s], b [T]) last sample taken

    def field_rate(self, t_s: float, field_body) -> np.ndarray | None:
        """Backward difference (T/s) from the previous sample to (t_s, field_body), or None."""
        previous = self.previous
        if previous is None or t_s <= previous[0]:
            return None
        return (np.asarray(field_body, dtype=float) - previous[1]) / (t_s - previous[0])

    def command(self, t_s: float, omega_body, field_body) -> tuple[np.ndarray, np.ndarray, bool]:
        """(saturated dipole (..., 3) A m^2, saturated axes (..., 3), derivative available) at the
        control instant t_s (s) from the (measured) absolute rate (rad/s) and field (T), body axes.
        The field becomes the previous sample of the next call."""
        b = np.array(field_body, dtype=float)
        ok = True
        if self.law == 'rate':
            raw = laws.rate_feedback(omega_body, b, self.gain)
        else:
            rate = self.field_rate(t_s, b)
            if rate is None:
                raw, ok = np.zeros_like(b), False
            elif self.law == 'bdot':
                raw = laws.bdot(rate, self.bdot_gain)
            else:
                raw = laws.modified_bdot(b, rate, self.gain)
        self.previous = (float(t_s), b)
        dipole, saturated = laws.saturate(raw, self.max_dipole, self.saturation)
        return dipole, saturated, ok


@dataclass(frozen=True)
class SensorConfig:
    """Magnetometer and rate gyro of the controller's inputs (SI, body axes); defaults ideal.

    ``coupling_t_per_am2``: 9 row-major entries of C (T per A m^2): the field the coils make at the
    magnetometer per unit dipole, added to the measurement at the sample instant.
    """

    magnetometer_sigma_t: float = 0.0
    magnetometer_bias_t: tuple[float, float, float] = (0.0, 0.0, 0.0)
    coupling_t_per_am2: tuple[float, ...] = (0.0,) * 9
    gyro_sigma_radps: float = 0.0
    gyro_bias_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def coupling(self) -> np.ndarray:
        values = finite_array('coupling_t_per_am2', self.coupling_t_per_am2)
        if values.size != 9:
            raise ValueError(f'coupling_t_per_am2 must be 9 numbers (3x3 row-major), got {values.size}')
        return values.reshape(3, 3)

    def build(self, seed: int) -> tuple[sensors.Magnetometer, sensors.RateGyro]:
        """The two sensors with their named noise streams of ``seed``."""
        return (sensors.Magnetometer(self.magnetometer_sigma_t, self.magnetometer_bias_t,
                                     stream(seed, STREAMS[0]), self.coupling()),
                sensors.RateGyro(self.gyro_sigma_radps, self.gyro_bias_radps, stream(seed, STREAMS[1])))

    def as_dict(self) -> dict:
        return {'magnetometer_sigma_T': float(self.magnetometer_sigma_t),
                'magnetometer_bias_T': [float(v) for v in self.magnetometer_bias_t],
                'coupling_T_per_Am2': [float(v) for v in self.coupling_t_per_am2],
                'gyro_sigma_radps': float(self.gyro_sigma_radps),
                'gyro_bias_radps': [float(v) for v in self.gyro_bias_radps],
                'noise_streams': list(STREAMS)}


def duty_split(t0, t1, next_instant, duty_off) -> list[tuple[object, object, bool]]:
    """[(start, end, coils on)] covering [t0, t1) when the coils are off over
    [next_instant - duty_off, next_instant) (ints in ns or floats in s; [t0, t1) must not contain
    a control instant other than at most next_instant as its end)."""
    switch = next_instant - duty_off
    if duty_off <= 0 or switch >= t1:
        return [(t0, t1, True)]
    if switch <= t0:
        return [(t0, t1, False)]
    return [(t0, switch, True), (switch, t1, False)]


def is_control_instant(t_ns: int, control_period_ns: int) -> bool:
    """True when the controller answers the state stamped t_ns [ns]: every state if the period is
    0, else the states at whole multiples of the period in sim time (t = k * period). The plant
    (which waits for those commands) and the controller (which sends them) both apply this rule,
    so each knows the other's instants without watching the traffic."""
    return control_period_ns <= 0 or t_ns % control_period_ns == 0


@dataclass
class ControlSchedule:
    """The control instants of the sampled law when the control period changes once, at a mode
    change (the mission leaving its detumble phase): ``period_ns`` before it, ``after_ns`` from the
    switch on (0: no change). The plant and the controller each hold one, fed the same decision
    time, so that each still knows the other's instants without watching the traffic.

    The switch is at the first whole multiple of ``after_ns`` strictly after the decision time
    (:meth:`switch_after`): a tick both nodes reach later than the decision, and a control instant
    of the old period too (``after_ns`` is a whole multiple of ``period_ns``), so no instant is
    missed or doubled at the change. Times in integer ns of sim time.
    """

    period_ns: int
    after_ns: int = 0
    switch_ns: int | None = None

    def __post_init__(self) -> None:
        if self.after_ns < 0 or self.period_ns < 0:
            raise ValueError(f'control periods must be >= 0, got {self.period_ns} and {self.after_ns} ns')
        if self.after_ns and self.period_ns and self.after_ns % self.period_ns:
            raise ValueError(f'the period after the change ({self.after_ns} ns) must be a whole '
                             f'multiple of the period before it ({self.period_ns} ns)')

    def switch_after(self, decided_ns: int) -> int | None:
        """Fix the switch from a decision at ``decided_ns``; returns the switch time (None when
        the period does not change). A second decision keeps the first switch."""
        if self.after_ns <= 0:
            return None
        if self.switch_ns is None:
            self.switch_ns = (decided_ns // self.after_ns + 1) * self.after_ns
        return self.switch_ns

    def period_at(self, t_ns: int) -> int:
        """The control period in force at ``t_ns`` [ns]."""
        switched = self.switch_ns is not None and t_ns >= self.switch_ns
        return self.after_ns if switched else self.period_ns

    def is_control_instant(self, t_ns: int) -> bool:
        """:func:`is_control_instant` with the period in force at ``t_ns``."""
        return is_control_instant(t_ns, self.period_at(t_ns))

    def next_instant(self, t_ns: int) -> int | None:
        """The first control instant strictly after ``t_ns`` [ns]; None for period 0 (every state)."""
        period = self.period_at(t_ns)
        if period <= 0:
            return self.switch_ns if self.switch_ns is not None and self.switch_ns > t_ns else None
        candidate = (t_ns // period + 1) * period
        if self.switch_ns is not None and t_ns < self.switch_ns <= candidate:
            return self.switch_ns
        return candidate


def coils_on_at(t_ns: int, period_ns: int, duty_off_ns: int) -> bool:
    """Whether the coils drive at the sample instant t_ns (the left limit): False in the off windows
    (t_k - duty_off, t_k] of every control instant t_k = k * period (none without duty cycling)."""
    if duty_off_ns <= 0 or period_ns <= 0:
        return True
    phase = t_ns % period_ns
    return not (phase == 0 or phase > period_ns - duty_off_ns)


def check_duty(duty_off: float, control_period: float | None) -> float:
    """``duty_off`` (s) validated against the control period: 0 <= duty_off < control_period."""
    value = float(duty_off)
    if not math.isfinite(value) or value < 0.0:
        raise ValueError(f'duty_off must be a finite number >= 0 s, got {duty_off!r}')
    if value > 0.0 and (control_period is None or value >= control_period):
        raise ValueError(f'duty_off ({value} s) must be shorter than the control period '
                         f'({control_period} s)')
    return value
