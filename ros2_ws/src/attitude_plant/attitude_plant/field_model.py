"""The attitude plant's geomagnetic field model parameters (plant only: the controller designs its
gain (30) from the dipole parameters whatever field the plant simulates).

- ``field_model``: ``dipole`` (default: the tilted dipole of Eq. (5) / ``field.field_eci`` from
  ``dipole_moment_tm3``, ``dipole_tilt_deg``, ``beta_m_deg``) or ``igrf`` (IGRF-14 through ppigrf,
  :mod:`gnc_core.attitude.igrf`: ``beta_m_deg`` and the dipole constants are then not used by the
  plant; the Earth's orientation is the GMST of the epoch plus ``earth_rate_radps`` t);
- ``field_epoch_utc``: the UTC date-time of t = 0 (ISO 8601), within IGRF-14's 1900-2030;
- ``igrf_table_step_s``: node spacing of the IGRF table along the circular orbit (orbit from the
  parameters; with ``orbit_source: orbit_state`` the IGRF is evaluated at the tick's positions).

A bad value raises ``ParameterError`` naming the parameter (exit code 2).
"""

from __future__ import annotations

import dataclasses
import math

from gnc_core.attitude import igrf
from gnc_core.attitude.plant import OrbitConfig
from gnc_sim import lockstep
from gnc_sim.lockstep import ParameterError

from . import params

FIELD_MODELS = ('dipole', 'igrf')
DEFAULT_EPOCH = '2025-01-01T00:00:00'


def declare(node, orbit: OrbitConfig) -> OrbitConfig:
    """Declare (Node) or read (dict) the field-model parameters; ``orbit`` with its ``igrf`` set."""
    model = params.choice('field_model', params.get(
        node, 'field_model', 'dipole',
        "Geomagnetic field the plant simulates: 'dipole' (the tilted dipole of Eq. (5), from "
        "dipole_moment_tm3, dipole_tilt_deg, beta_m_deg) or 'igrf' (IGRF-14 via ppigrf at "
        'field_epoch_utc; beta_m_deg and the dipole constants are then not used by the plant)'),
        FIELD_MODELS)
    epoch_text = params.get(node, 'field_epoch_utc', DEFAULT_EPOCH,
                            'UTC date-time of t = 0 for the IGRF (ISO 8601, e.g. 2025-01-01T00:00:00; '
                            'IGRF-14 is valid 1900-01-01 to 2030-01-01); the ECI -> ECEF angle is the '
                            'GMST of this epoch plus earth_rate_radps * t')
    step = lockstep.number('igrf_table_step_s', params.get(
        node, 'igrf_table_step_s', 10.0,
        'Node spacing [s] of the IGRF table along the circular orbit, cubic interpolation '
        'between nodes (10 s: < 0.001 nT error on the paper\'s orbit)'), strictly_above=0.0)
    if model == 'dipole':
        return orbit
    if not isinstance(epoch_text, str):
        raise ParameterError('field_epoch_utc', f'must be an ISO 8601 string, got {epoch_text!r}')
    try:
        model_igrf = igrf.IgrfModel(igrf.parse_epoch(epoch_text), earth_rate=orbit.model.earth_rate,
                                    table_step=step)
    except ValueError as exc:
        raise ParameterError('field_epoch_utc', str(exc)) from None
    if orbit.neglect_field_rotation:
        raise ParameterError('field_model', "'igrf' needs neglect_field_rotation = false (case A* "
                                            'freezes the dipole field)')
    return dataclasses.replace(orbit, igrf=model_igrf)


def describe(orbit: OrbitConfig) -> str:
    """One log line on the field model in use."""
    if orbit.igrf is None:
        return 'field model: tilted dipole (Eq. (5))'
    m = orbit.igrf
    return (f'field model: IGRF-14 (ppigrf, degree {m.max_degree}) at {m.epoch.isoformat()} UTC, '
            f'GMST0 = {math.degrees(m.theta0):.6f} deg, Earth rate {m.earth_rate} rad/s, '
            f'table step {m.table_step} s; beta_m_deg and the dipole constants unused by the plant')
