"""Named sets of Earth constants (SI). The standard set is the default; the paper's is for reproduction.

The NMPC paper (Samsam & Chhabra) uses mu = 398601.2 km^3/s^2 and R_e = 6371 km (the mean radius,
not the equatorial radius J2 is normalised to): see ../shared/notes/paper-errata.md, "Elsewhere".
"""

from __future__ import annotations

import dataclasses
import math


@dataclasses.dataclass(frozen=True)
class EarthConstants:
    """Gravity-field constants of a J2 Earth.

    mu: gravitational parameter [m^3/s^2]; r_e: reference (equatorial) radius J2 is normalised
    to [m]; j2: second zonal harmonic [-]; name: label recorded with results.
    """

    mu: float
    r_e: float
    j2: float
    name: str = 'custom'

    def __post_init__(self):
        for field in ('mu', 'r_e'):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'EarthConstants.{field} must be a positive finite number, got {value!r}')
        if not (isinstance(self.j2, (int, float)) and math.isfinite(self.j2) and self.j2 >= 0):
            raise ValueError(f'EarthConstants.j2 must be a non-negative finite number, got {self.j2!r}')

    @property
    def j2_strength(self) -> float:
        """J = 3 mu J2 R_e^2 / 4 [m^5/s^2], the factor of the mean potential (10) and of (B.1)."""
        return 0.75 * self.mu * self.j2 * self.r_e ** 2

    def with_j2_scaled(self, factor: float) -> 'EarthConstants':
        """The same set with J2 multiplied by ``factor`` (used by the J2-scaling tests)."""
        return dataclasses.replace(self, j2=self.j2 * factor, name=f'{self.name}*J2x{factor:g}')


STANDARD = EarthConstants(mu=398600.4418e9, r_e=6378.137e3, j2=1.08263e-3, name='standard')
"""Default: WGS-84/EGM-96 style mu, equatorial radius and J2."""

PAPER = EarthConstants(mu=398601.2e9, r_e=6371.0e3, j2=1.0826e-3, name='paper')
"""The NMPC paper's constants (Sections 2.1 and 2.2), for reproducing its numbers only."""

CONSTANT_SETS = {c.name: c for c in (STANDARD, PAPER)}


def constants_by_name(name: str) -> EarthConstants:
    """Look up a named constant set ('standard' or 'paper'); ValueError for an unknown name."""
    try:
        return CONSTANT_SETS[name]
    except KeyError:
        raise ValueError(f'constants: unknown set {name!r}, expected one of {sorted(CONSTANT_SETS)}') from None
