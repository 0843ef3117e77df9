"""The four parameters of a spacecraft's propulsion (``gnc_core.propulsion.Propulsion``), declared and
validated the same way by the orbit plant (``<name>.thrust_n`` ..., the truth) and by guidance
(``propulsion.thrust_n`` ..., its onboard model of the servicer). In gnc_sim because guidance is flight
software and must not import the plant package. A scenario gives both one YAML anchor
(``&servicer_propulsion``), so that the onboard model is the spacecraft unless a study says otherwise.

Each bad value raises ``gnc_sim.lockstep.ParameterError`` naming the parameter (exit code 2).
"""

from __future__ import annotations

from gnc_core.propulsion import Propulsion
from gnc_sim import lockstep
from gnc_sim.lockstep import ParameterError

DEFAULTS = Propulsion()


def declare_propulsion(node, prefix: str, whose: str, defaults: Propulsion = DEFAULTS) -> Propulsion:
    """Declare ``<prefix>thrust_n``, ``mass_kg``, ``isp_s``, ``propellant_kg`` on ``node`` (descriptions
    name ``whose`` propulsion they are) and return the validated Propulsion."""
    number, declare = lockstep.number, lockstep.declare
    mass = number(f'{prefix}mass_kg', declare(
        node, f'{prefix}mass_kg', defaults.mass_kg, f'Initial (wet) mass of {whose} [kg] (the NMPC paper\'s (24) '
        'implies 354 kg)'), strictly_above=0.0)
    isp = number(f'{prefix}isp_s', declare(
        node, f'{prefix}isp_s', defaults.isp_s, f'Specific impulse of {whose} [s] (the paper: 300 s)'),
        strictly_above=0.0)
    thrust = number(f'{prefix}thrust_n', declare(
        node, f'{prefix}thrust_n', defaults.thrust_n, f'Thrust of {whose} [N] (the paper: 10 kN): a burn of '
        '|dv| over burn_duration_s needs mass |dv| / burn_duration_s at its start'), strictly_above=0.0)
    propellant = number(f'{prefix}propellant_kg', declare(
        node, f'{prefix}propellant_kg', defaults.propellant_kg, f'Propellant of {whose} at the start [kg], part of '
        f'{prefix}mass_kg: the delta-v budget Isp g0 ln(m0 / (m0 - propellant)) (220 kg: 2,858 m/s)'), minimum=0.0)
    if propellant >= mass:
        raise ParameterError(f'{prefix}propellant_kg', f'must be below {prefix}mass_kg = {mass!r} kg (the dry mass '
                             f'must be > 0), got {propellant!r}')
    return Propulsion(thrust_n=thrust, mass_kg=mass, isp_s=isp, propellant_kg=propellant)
