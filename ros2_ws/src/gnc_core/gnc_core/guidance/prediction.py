"""NMPC process models (Sec. 4.1, eqs. 21, 25-27) evaluated for a batch of candidate impulses (SI, ECI).

A prediction starts from the plant's published *osculating* Cartesian ECI state rv0 [m, m/s] at the
burn start t0 (the feedback of Algorithm 1) and returns osculating Cartesian states at times
after the burn, for Z candidate impulses dv (Z, 3) [m/s, ECI] at once. The burn is the paper's
constant acceleration u = dv / burn_duration over [t0, t0 + burn_duration] (eq. 24, 30 s). A caller
tracking an impulsive reference should centre the burn on the reference impulse time t_i
(t0 = t_i - burn_duration / 2): a burn starting at t_i acts on average 15 s late, ~1.5 km of
along-track offset per 100 m/s that the optimiser would otherwise have to absorb.

Models (``MODELS``):

- ``'paper'``: mean secular J2 motion (11) + first-order long-periodic terms (A.1, corrected), the
  paper's process model (25). Mean <-> osculating with the 'long_periodic' map of orbit.periodic.
- ``'first_order'``: mean secular motion + the full corrected first-order map (long- and
  short-periodic, m = 0 and m = 2 terms): Brouwer's complete first-order theory.
- ``'cowell'``: batch fixed-step RK4 Cowell integration of point mass + J2 on the Cartesian state,
  the burn integrated as a constant ECI acceleration.

Feedback and impulse for the mean models (errata: B applied to mean elements drifts): the
osculating feedback rv0 is converted to mean elements with the model's *own* inverse map; the
mean elements are propagated to the burn midpoint t0 + burn_duration / 2 (exact solution of (11);
the paper's Euler steps of 0.1 s agree with it, see tests), mapped to the osculating Cartesian
state, the impulse dv is added to the velocity there, and the result is re-mapped to mean
elements. The 30 s constant-acceleration burn is replaced by the equivalent impulse at its
midpoint, dv_eq = (I + G burn^2 / 24) dv with G = mu (3 r r^T / r^2 - I) / r^3 the point-mass gravity
gradient there (linearising about the coast, this matches the burn's end position and velocity to
second order in the burn duration with no position jump). The plain midpoint impulse leaves a
radial velocity error n^2 dv burn^2 / 12 (about 17 m after 1900 s for 100 m/s); the corrected
one about 2 cm (tests, against DOP853 through the finite burn).

The mean propagation of (11) is exact in closed form, so a mean-model prediction costs one inverse
map per candidate plus one forward map per output time, independent of the horizon length.
"""

from __future__ import annotations

import dataclasses
import math
from typing import NamedTuple

import numpy as np

from ..orbit import cowell, elements as el, j2_mean, periodic
from ..orbit._checks import as_vectors
from ..orbit.constants import STANDARD, EarthConstants

MODELS = ('paper', 'first_order', 'cowell')
_MAP_OF_MODEL = {'paper': 'long_periodic', 'first_order': 'first_order'}
_INVERSE_TOL = 1e-7  # on the last change; the iteration contracts by ~J2 ~ 1e-3, so the error left is ~1e-10
_INVERSE_MAX_ITER = 20
_MAX_ECCENTRICITY = 0.95  # candidates beyond this (or unbound) are reported invalid, not propagated


class BurnMidpoint(NamedTuple):
    """The unthrusted state at a burn's midpoint (``ProcessModel.burn_midpoint``): mean equinoctial
    elements x_mean (6,), osculating ECI state rv (6,) [m, m/s], point-mass gravity gradient there
    (3, 3) [1/s^2], and the model's periodic offset delta(x_mean) (6,) (the inverse map's start)."""

    x_mean: np.ndarray
    rv: np.ndarray
    gradient: np.ndarray
    delta: np.ndarray


@dataclasses.dataclass(frozen=True)
class ProcessModel:
    """A selectable NMPC process model (see module docstring).

    name: 'paper' | 'first_order' | 'cowell'; constants: Earth constant set; burn_duration [s]:
    Delta t_burn of (24); cowell_step [s]: longest RK4 step of the coast; cowell_burn_steps: RK4
    steps over the burn.
    """

    name: str = 'first_order'
    constants: EarthConstants = STANDARD
    burn_duration: float = 30.0
    cowell_step: float = 30.0
    cowell_burn_steps: int = 3

    def __post_init__(self):
        if self.name not in MODELS:
            raise ValueError(f'ProcessModel.name must be one of {MODELS}, got {self.name!r}')
        for field in ('burn_duration', 'cowell_step'):
            value = getattr(self, field)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ValueError(f'ProcessModel.{field} must be a positive finite number [s], got {value!r}')
        if not (isinstance(self.cowell_burn_steps, int) and self.cowell_burn_steps >= 1):
            raise ValueError(f'ProcessModel.cowell_burn_steps must be an integer >= 1, got {self.cowell_burn_steps!r}')

    @property
    def map_model(self) -> str | None:
        """The orbit.periodic map of a mean model ('long_periodic' or 'first_order'); None for Cowell."""
        return _MAP_OF_MODEL.get(self.name)

    # --- mean <-> osculating with the model's own map -------------------------------------------

    def to_mean(self, rv):
        """Mean equinoctial elements (..., 6) of osculating Cartesian ECI states rv (..., 6) (mean models)."""
        self._require_mean_model()
        return periodic.cartesian_to_mean(rv, self.constants, self.map_model)

    def to_cartesian(self, x_mean):
        """Osculating Cartesian ECI states (..., 6) of mean equinoctial elements (..., 6) (mean models)."""
        self._require_mean_model()
        return periodic.mean_to_cartesian(x_mean, self.constants, self.map_model)

    def _require_mean_model(self):
        if self.map_model is None:
            raise ValueError(f'process model {self.name!r} has no mean elements')

    # --- predictions -------------------------------------------------------------------------------

    def coast(self, rv0, dt):
        """Osculating states (..., 6) at times dt [s] after rv0 (6,), no thrust. dt: any shape, >= 0."""
        rv0 = as_vectors(rv0, 'rv0', 6)
        dt = _check_offsets(dt, 'dt')
        if self.map_model is None:
            return _rk4_coast(np.broadcast_to(rv0, dt.shape + (6,)), dt, self.constants, self.cowell_step)
        x_mean = self.to_mean(rv0)
        return self.to_cartesian(j2_mean.propagate_mean(x_mean, dt, self.constants))

    def predict(self, rv0, dv_eci, horizon, fractions, midpoint=None):
        """Osculating states after a burn dv, for a batch of candidates, on a grid of each one's horizon.

        rv0 (6,): osculating ECI state at the burn start t0 [m, m/s]. dv_eci (Z, 3) [m/s]: candidate
        impulses (ECI), spread over [t0, t0 + burn_duration]. horizon (Z,) or scalar [s]: each
        candidate's horizon length after t0 (> burn_duration). fractions (K,): increasing, in (0, 1];
        the output times are dt = burn_duration + fractions * (horizon - burn_duration) after t0.
        Returns (dt (Z, K), states (Z, K, 6), valid (Z,)); candidates whose post-burn orbit is unbound
        or has e >= 0.95 are invalid and their states are NaN. midpoint: the BurnMidpoint
        ``burn_midpoint(rv0)``, if already computed (mean models only).
        """
        rv0 = as_vectors(rv0, 'rv0', 6)
        if rv0.shape != (6,):
            raise ValueError(f'rv0 must have shape (6,), got {rv0.shape}')
        dv_eci = as_vectors(dv_eci, 'dv_eci', 3)
        if dv_eci.ndim != 2:
            raise ValueError(f'dv_eci must have shape (Z, 3), got {dv_eci.shape}')
        horizon = np.broadcast_to(np.asarray(horizon, dtype=float), dv_eci.shape[:1])
        if not np.all(np.isfinite(horizon)) or np.any(horizon <= self.burn_duration):
            raise ValueError(f'horizon must be finite and longer than the burn ({self.burn_duration} s)')
        fractions = np.asarray(fractions, dtype=float)
        if (fractions.ndim != 1 or fractions.size == 0 or not np.all(np.isfinite(fractions))
                or np.any(np.diff(fractions) <= 0) or fractions[0] <= 0 or fractions[-1] > 1):
            raise ValueError('fractions must be a non-empty increasing 1-D array in (0, 1]')
        coast_span = horizon - self.burn_duration
        dt = self.burn_duration + fractions[None, :] * coast_span[:, None]
        if self.map_model is None:
            states, valid = self._predict_cowell(rv0, dv_eci, coast_span, fractions)
        else:
            states, valid = self._predict_mean(rv0, dv_eci, dt, midpoint)
        return dt, states, valid

    def burn_midpoint(self, rv0) -> BurnMidpoint:
        """The coast's state at the burn midpoint t0 + burn/2 (no thrust) and what the impulse there needs.

        Depends only on the feedback rv0, so a horizon problem computes it once for all candidates.
        """
        x_mid = j2_mean.propagate_mean(self.to_mean(rv0), 0.5 * self.burn_duration, self.constants)
        rv_mid = self.to_cartesian(x_mid)
        return BurnMidpoint(x_mid, rv_mid, _gravity_gradient(rv_mid[:3], self.constants.mu),
                            periodic.periodic_delta(x_mid, self.constants, self.map_model))

    def _predict_mean(self, rv0, dv_eci, dt, midpoint=None):
        half_burn = 0.5 * self.burn_duration
        mid = self.burn_midpoint(rv0) if midpoint is None else midpoint
        dv_eq = dv_eci + self.burn_duration ** 2 / 24.0 * np.einsum('zi,ij->zj', dv_eci, mid.gradient)
        rv_after = np.concatenate([np.broadcast_to(mid.rv[:3], dv_eci.shape), mid.rv[3:] + dv_eq], axis=-1)
        valid = _bound_and_elliptic(rv_after, self.constants.mu)
        safe = np.where(valid[:, None], rv_after, mid.rv)   # invalid candidates: computed on a dummy
        x_after = self._to_mean_near(safe, mid.delta)
        x_after = x_after[:, None, :]        # each candidate's a, e, i hold along its mean propagation
        x_nodes = j2_mean._propagate_mean(x_after, dt - half_burn, self.constants)
        states = periodic._mean_to_cartesian(x_nodes, self.constants, self.map_model, base=x_after)
        states[~valid] = np.nan
        return states, valid

    def _to_mean_near(self, rv, delta_near):
        """Inverse map of rv (Z, 6) by the fixed point x <- x_osc - delta(x), started from the periodic
        offset delta_near (6,) at a nearby mean state (the pre-impulse one): 2-3 iterations instead of 4-6.

        Stops when the last iteration moved a by < 1e-7 relative and the other elements by < 1e-7: the
        map contracts by O(J2) ~ 1e-3 per iteration, so the error left is ~1e-10 (< 1 mm in a); for
        impulses up to ~1 km/s that is 2 iterations.
        """
        x_osc = el.cartesian_to_equinoctial(rv, self.constants.mu)
        x = x_osc - delta_near
        # The iterates stay within ~J2 of x_osc (e < 0.95 here), so valid elements: no checks in the loop
        # (an iterate gone bad would give NaN, hence no convergence and the RuntimeError below).
        for _ in range(_INVERSE_MAX_ITER):
            new = x_osc - periodic._periodic_delta(x, self.constants, self.map_model)
            change = np.abs(new - x)
            change[..., 5] = np.abs(el.wrap_to_pi(new[..., 5] - x[..., 5]))
            change[..., 0] /= x_osc[..., 0]
            x = new
            if np.all(change < _INVERSE_TOL):
                x[..., 5] = el.wrap_to_2pi(x[..., 5])
                return x
        raise RuntimeError(f'mean-element inverse map did not converge (max change {change.max():.3g})')

    def _predict_cowell(self, rv0, dv_eci, coast_span, fractions):
        acceleration = dv_eci / self.burn_duration
        rv = np.broadcast_to(rv0, dv_eci.shape[:1] + (6,)).copy()
        h = self.burn_duration / self.cowell_burn_steps
        for _ in range(self.cowell_burn_steps):
            rv = _rk4_step(rv, h, self.constants, acceleration)
        valid = _bound_and_elliptic(rv, self.constants.mu)
        rv = np.where(valid[:, None], rv, np.broadcast_to(rv0, rv.shape))
        states = np.empty(rv.shape[:1] + fractions.shape + (6,))
        previous = 0.0
        for index, fraction in enumerate(fractions):
            # One segment of the common fraction grid; each candidate steps through its own span.
            rv = _rk4_coast(rv, (fraction - previous) * coast_span, self.constants, self.cowell_step)
            states[:, index] = rv
            previous = fraction
        states[~valid] = np.nan
        return states, valid


def _check_offsets(dt, name):
    dt = np.asarray(dt, dtype=float)
    if not np.all(np.isfinite(dt)):
        raise ValueError(f'{name} contains NaN or Inf')
    if np.any(dt < 0):
        raise ValueError(f'{name}: times must be >= 0 [s] (predictions run forward)')
    return dt


def _gravity_gradient(r, mu):
    """Point-mass gravity gradient d(acceleration)/dr (3, 3) [1/s^2] at r (3,) [m] (symmetric)."""
    radius = np.linalg.norm(r)
    r_hat = r / radius
    return mu / radius ** 3 * (3.0 * np.outer(r_hat, r_hat) - np.eye(3))


def _bound_and_elliptic(rv, mu):
    """(Z,) True where rv is on an elliptic orbit with e < _MAX_ECCENTRICITY."""
    r, v = rv[..., :3], rv[..., 3:]
    r_sq, v_sq, r_dot_v = np.sum(r * r, axis=-1), np.sum(v * v, axis=-1), np.sum(r * v, axis=-1)
    energy = 0.5 * v_sq - mu / np.sqrt(r_sq)
    ecc_sq = 1.0 + 2.0 * energy * (r_sq * v_sq - r_dot_v * r_dot_v) / (mu * mu)   # e^2 = 1 + 2 E |r x v|^2 / mu^2
    return (energy < 0) & (ecc_sq < _MAX_ECCENTRICITY ** 2) & np.all(np.isfinite(rv), axis=-1)


def _rk4_step(rv, h, constants, acceleration=None):
    """One classical RK4 step of the Cowell J2 dynamics; h scalar or (..., 1) per state [s]."""
    k1 = cowell.derivative(rv, constants, acceleration)
    k2 = cowell.derivative(rv + 0.5 * h * k1, constants, acceleration)
    k3 = cowell.derivative(rv + 0.5 * h * k2, constants, acceleration)
    k4 = cowell.derivative(rv + h * k3, constants, acceleration)
    return rv + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


def _rk4_coast(rv, span, constants, max_step):
    """Coast each state rv[...] for its own span[...] [s] with equal RK4 steps no longer than max_step.

    Every state takes the same number of steps (the longest span decides), each with its own step
    length span / n, so a whole batch with different end times advances in one vectorised loop.
    """
    span = np.asarray(span, dtype=float)
    n_steps = max(1, int(np.ceil(span.max(initial=0.0) / max_step - 1e-9)))
    h = (span / n_steps)[..., None]
    out = np.array(rv, dtype=float)
    for _ in range(n_steps):
        out = _rk4_step(out, h, constants)
    return out
