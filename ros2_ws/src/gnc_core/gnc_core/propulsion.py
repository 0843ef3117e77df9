"""A spacecraft's propulsion and the most one burn can fly (SI): the rocket equation and the thrust.

One model for the orbit plant (which refuses a command above either limit, the truth) and guidance
(which plans within them from its onboard model of the same spacecraft), so that both compute the
same numbers from the same four figures: thrust T [N], initial (wet) mass m0 [kg], specific impulse
Isp [s] and propellant [kg] (part of m0; dry mass m_dry = m0 - propellant > 0).

- Delta-v capacity (Tsiolkovsky): Isp g0 ln(m0 / m_dry).
- Per-burn delta-v: a burn can spend at most the propellant left. After burns of |dv| summing to
  ``spent`` [m/s] the mass is m = m0 exp(-spent / (Isp g0)), and the rocket equation over the
  propellant left gives Isp g0 ln(m / m_dry) = capacity - spent (``delta_v_left``).
- Thrust: a burn of |dv| over ``duration`` flown at constant acceleration |dv| / duration needs the
  thrust m(start) |dv| / duration, largest at its start (the mass falls during it), so
  |dv| <= T duration / m(start) (``thrust_delta_v``). ``m(start)`` defaults to m0: the heaviest, the
  strictest (the plant without a mass model checks against m0).

``burn_limit`` is the smaller of the two: the largest |dv| [m/s] one burn can fly. A value within
``ROUND_OFF`` (relative) of a limit is at the limit (``within``): a burn planned exactly at the limit
(scaled onto it) must not be refused on the last bit of its norm.

Defaults: the NMPC paper's servicer (Sec. 4: T = 10 kN, Isp = 300 s; 354 kg is what its burn-time
formula (24) implies for 1 km/s in 30 s); the 220 kg of propellant is ours (a budget of 2,858 m/s,
the paper's own flight of 2.56 km/s (Table 2) with 10 % to spare).
"""

from __future__ import annotations

import dataclasses
import math

G0 = 9.80665          # standard gravity [m/s^2] of the rocket equation
ROUND_OFF = 1e-9      # relative: a value this close above a limit is at it (~1 um/s on 1 km/s)
FIELDS = ('thrust_n', 'mass_kg', 'isp_s', 'propellant_kg')


@dataclasses.dataclass(frozen=True)
class Propulsion:
    """thrust_n [N], mass_kg (wet, at the start) [kg], isp_s [s], propellant_kg (of the mass) [kg].
    ValueError naming the field for a bad one."""

    thrust_n: float = 10000.0
    mass_kg: float = 354.0
    isp_s: float = 300.0
    propellant_kg: float = 220.0

    def __post_init__(self):
        for name in ('mass_kg', 'isp_s', 'thrust_n'):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'{name} must be finite and > 0, got {value!r}')
        value = self.propellant_kg
        if not (isinstance(value, (int, float)) and math.isfinite(value) and 0 <= value < self.mass_kg):
            raise ValueError(f'propellant_kg must be >= 0 and below mass_kg ({self.mass_kg!r} kg: the dry mass '
                             f'must be > 0), got {value!r}')

    @property
    def exhaust_velocity_mps(self) -> float:
        """Isp g0 [m/s]."""
        return self.isp_s * G0

    @property
    def dry_mass_kg(self) -> float:
        return self.mass_kg - self.propellant_kg

    @property
    def delta_v_capacity_mps(self) -> float:
        """The whole propellant's delta-v, Isp g0 ln(m0 / m_dry) [m/s]."""
        return self.exhaust_velocity_mps * math.log(self.mass_kg / self.dry_mass_kg)

    @property
    def max_acceleration_mps2(self) -> float:
        """Thrust over the initial mass, T / m0 [m/s^2]: the strictest acceleration limit."""
        return self.thrust_n / self.mass_kg

    def mass_after(self, spent_mps: float) -> float:
        """Mass [kg] after burns of |dv| summing to spent_mps [m/s]: m0 exp(-spent / (Isp g0)) (not
        below the dry mass)."""
        return max(self.dry_mass_kg, self.mass_kg * math.exp(-spent_mps / self.exhaust_velocity_mps))

    def propellant_left(self, spent_mps: float) -> float:
        """Propellant [kg] left after spent_mps [m/s]."""
        return max(0.0, self.mass_kg * math.exp(-spent_mps / self.exhaust_velocity_mps) - self.dry_mass_kg)

    def delta_v_left(self, spent_mps: float) -> float:
        """The per-burn delta-v limit after spent_mps [m/s]: the rocket equation over the propellant left,
        Isp g0 ln(m / m_dry) = capacity - spent (>= 0) [m/s]."""
        return max(0.0, self.delta_v_capacity_mps - spent_mps)

    def thrust_delta_v(self, duration_s: float, mass_kg: float | None = None) -> float:
        """The most |dv| [m/s] the thrust flies in a burn of duration_s [s] at constant acceleration from
        mass_kg at its start (default m0, the strictest): T duration / m."""
        return self.thrust_n / (self.mass_kg if mass_kg is None else mass_kg) * duration_s

    def burn_limit(self, duration_s: float, spent_mps: float = 0.0, mass_kg: float | None = None) -> float:
        """The largest |dv| [m/s] one burn of duration_s [s] can fly after spent_mps [m/s]: the smaller of
        ``delta_v_left(spent_mps)`` and ``thrust_delta_v(duration_s, mass_kg)``."""
        return min(self.delta_v_left(spent_mps), self.thrust_delta_v(duration_s, mass_kg))

    def describe(self) -> str:
        return (f'thrust {self.thrust_n:g} N, mass {self.mass_kg:g} kg of which propellant {self.propellant_kg:g} kg, '
                f'Isp {self.isp_s:g} s (delta-v capacity {self.delta_v_capacity_mps:.6g} m/s, acceleration up to '
                f'{self.max_acceleration_mps2:.6g} m/s^2)')


def within(value: float, limit: float) -> bool:
    """value <= limit, up to ROUND_OFF (relative)."""
    return value <= limit * (1.0 + ROUND_OFF)
