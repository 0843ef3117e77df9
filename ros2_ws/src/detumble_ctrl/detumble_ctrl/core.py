"""Functional core of the detumble controller node (plain numpy, no rclpy), over
:mod:`gnc_core.detumble.laws` (Avanzini & Giulietti, JGCD 2012):

- ``rate_feedback``: Eqs. (8)/(14), m = -(k_w / |b|) (b_hat x omega), omega absolute, body axes;
- ``bdot``: the standard B-dot of Fig. 6, m = -K db/dt, K = k_w / |b_mean|^2;
- ``bdot_modified``: Eq. (15), m = -(k_w / |b|) d(b_hat)/dt;

then per-coil saturation at ``max_dipole`` ('clip' each coil, or 'scale' the vector).

Gain: k_w = ``gain_nms`` if given, else ``gain_scale`` times the nominal gain (30)
k-bar_w = 2 Omega (1 + sin xi_m) J_min, with xi_m chosen by ``gain_xi``: 'initial' (the orbit's
inclination on the geomagnetic equator at t = 0, as ``gnc_core.detumble.simulate`` does),
'inclination' (xi_m = i) or 'value' (``gain_xi_deg``). |b_mean| of the B-dot gain: ``mean_field_t``
if given, else the orbit mean of |b| for that xi_m (``gnc_core.attitude.field.mean_field_magnitude``).

The law with its memory is ``gnc_core.detumble.sampled.SampledLaw`` (:func:`sampled_law`), the
same code ``gnc_core.detumble.simulate`` runs with ``field_rate='sampled'``: the B-dot laws take
db/dt as the backward difference of the field samples at the control instants (the last valid
one before), what a flight B-dot does. The first sample has no derivative: zero dipole.

Inputs (``INPUTS``): ``truth`` (the plant's /attitude/state) or ``sensors`` (its magnetometer and
gyro measurements: the rate law from gyro + magnetometer, the B-dot laws from the magnetometer).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gnc_core.attitude import field as geomag
from gnc_core.detumble import laws, sampled

LAWS = ('rate_feedback', 'bdot', 'bdot_modified')
CORE_LAWS = dict(zip(LAWS, sampled.LAWS))      # node name -> gnc_core name
INPUTS = ('truth', 'sensors')
GAIN_XI = ('initial', 'inclination', 'value')
MIN_FIELD_T = 1e-12  # |b| below this is treated as no field (the geomagnetic field is ~1e-5 T)


@dataclass(frozen=True)
class Design:
    """Gains of one controller, every unstated choice explicit (SI)."""

    law: str
    nominal_gain_nms: float        # k-bar_w of (30)
    gain_nms: float                # k_w used
    gain_scale: float              # k_w / k-bar_w
    xi_m_rad: float                # xi_m entering (30) (and |b_mean|)
    gain_xi: str
    mean_field_t: float | None     # |b_mean| of the standard B-dot gain (None for other laws)
    bdot_gain: float | None        # K = k_w / |b_mean|^2 [A m^2 s / T]
    max_dipole_am2: float
    saturation: str

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def design(inertia, orbit, law: str, gain_nms: float = 0.0, gain_scale: float = 1.0,
           gain_xi: str = 'initial', gain_xi_deg: float = 0.0, mean_field_t: float = 0.0,
           max_dipole: float = 2.0, saturation: str = 'clip') -> Design:
    """The controller's gains from the inertia (3, 3), a ``gnc_core.attitude.plant.OrbitConfig``."""
    if law not in LAWS:
        raise ValueError(f'law must be one of {LAWS}, got {law!r}')
    if gain_xi == 'initial':
        xi = orbit.xi_m(0.0)
    elif gain_xi == 'inclination':
        xi = orbit.inclination_rad
    elif gain_xi == 'value':
        xi = math.radians(gain_xi_deg)
    else:
        raise ValueError(f'gain_xi must be one of {GAIN_XI}, got {gain_xi!r}')
    j_min = float(np.min(np.linalg.eigvalsh(np.asarray(inertia, dtype=float))))
    nominal = float(laws.nominal_gain(orbit.orbit_rate, j_min, xi))
    gain = gain_nms if gain_nms > 0.0 else gain_scale * nominal
    mean_field = k_bdot = None
    if law == 'bdot':
        mean_field = (mean_field_t if mean_field_t > 0.0
                      else float(geomag.mean_field_magnitude(orbit.radius_m, xi, orbit.model)))
        k_bdot = float(laws.bdot_gain(gain, mean_field))
    return Design(law=law, nominal_gain_nms=nominal, gain_nms=float(gain),
                  gain_scale=float(gain / nominal), xi_m_rad=float(xi), gain_xi=gain_xi,
                  mean_field_t=mean_field, bdot_gain=k_bdot, max_dipole_am2=float(max_dipole),
                  saturation=saturation)


def check_state(omega, field, quaternion=None) -> str | None:
    """Why a measured state cannot be used (None if it can): NaN/inf, or no field."""
    # math on the 3 or 4 numbers: numpy's per-call cost made this ~0.1 ms of every control tick
    if not all(map(math.isfinite, omega)):
        return f'angular velocity is not finite ({np.asarray(omega).tolist()})'
    if not all(map(math.isfinite, field)):
        return f'magnetic field is not finite ({np.asarray(field).tolist()})'
    if quaternion is not None and not all(map(math.isfinite, quaternion)):
        return f'quaternion is not finite ({np.asarray(quaternion).tolist()})'
    magnitude = math.sqrt(sum(float(v) * float(v) for v in field))
    if magnitude < MIN_FIELD_T:
        return f'magnetic field is zero (|b| = {magnitude:.3e} T < {MIN_FIELD_T} T)'
    return None


def sampled_law(d: Design) -> sampled.SampledLaw:
    """The discrete law of a design (one spacecraft), with its previous-sample memory."""
    return sampled.SampledLaw(CORE_LAWS[d.law], d.gain_nms,
                              d.bdot_gain if d.bdot_gain is not None else math.nan,
                              d.max_dipole_am2, d.saturation)
