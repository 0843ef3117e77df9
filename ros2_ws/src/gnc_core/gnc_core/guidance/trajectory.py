"""Multi-impulse smooth reference trajectory (NMPC paper, Section 3): the flyable reference X_d(t), u_d (SI, ECI).

A ``SmoothReference`` is a coplanar two-body trajectory of N tangential impulses: each Delta v_i is
along the servicer's velocity, so consecutive orbits are tangent at every impulse ((14)-(15) hold
by construction), and the last impulse matches the target's velocity. It is built from impulse
times and signed tangential Delta v (``from_impulses``), with exact Kepler motion between them
(``twobody.kepler_propagate``), and is refused (``ReferenceRefused``) if any orbit it flies has its
perigee below a floor (150 km above the equatorial radius by default).

``design.design_reference`` finds the least-total-Delta-v reference for a given transfer time and
``online.design_online`` the least-Delta-v one up to a maximum transfer time (both build on this
module, which imports neither; ``reference`` gathers all three in one import). This module holds
the object the rest of the system uses:
- ``state(t)``: X_d(t), the Cartesian ECI state [m, m/s] at any t >= 0 (right-continuous at the
  impulses; after t_f the servicer rides on the target's orbit);
- ``impulses``: u_d as impulse times [s] and Delta v vectors [m/s] in ECI; ``burn_accelerations``
  gives u_d = Delta v / Delta t_burn of Section 4 [m/s^2].
Orbit numbering follows the paper: orbit 1 is the parking orbit, orbit i + 1 is entered at impulse i.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from ..orbit import elements as el
from ..orbit._checks import as_finite, as_vectors
from ..orbit.constants import STANDARD, EarthConstants
from . import smooth
from .twobody import OrbitPlane, kepler_propagate, perigee_radius, planar_elements

EQUATORIAL_RADIUS_M = STANDARD.r_e            # the floor is measured from the true equatorial radius
DEFAULT_FLOOR_ALTITUDE_M = 150e3
COPLANAR_TOLERANCE_RAD = 1e-6                 # ~7 m out of plane at 7000 km


class ReferenceRefused(ValueError):
    """The reference (given or designed) violates a hard requirement, e.g. a perigee below the floor."""


@dataclasses.dataclass(frozen=True)
class ImpulseSchedule:
    """u_d of the reference: impulse times [s] (N,) and Delta v vectors [m/s] (N, 3) in ECI."""

    times: np.ndarray
    delta_v: np.ndarray


def _check_state(rv, name):
    rv = as_vectors(rv, name, 6)
    if rv.shape != (6,):
        raise ValueError(f'{name} must have shape (6,), got {rv.shape}')
    return rv


def check_coplanar(servicer_rv0, target_rv0, tolerance=COPLANAR_TOLERANCE_RAD):
    """Return the target's orbit plane; ValueError if the servicer's orbit is not in it (same sense of motion).

    The design covers the coplanar case of the paper only (no plane change).
    """
    plane = OrbitPlane.from_state(target_rv0)
    angle = float(plane.out_of_plane_angle(servicer_rv0))
    if not angle <= tolerance:
        raise ValueError(f'servicer_rv0: orbit is not coplanar with the target (angle between orbit normals '
                         f'{np.degrees(angle):.6g} deg > {np.degrees(tolerance):.3g} deg); only coplanar '
                         f'transfers are supported (no plane change)')
    return plane


@dataclasses.dataclass(frozen=True, eq=False)
class SmoothReference:
    """A tangential N-impulse two-body reference from ``servicer_rv0`` to the target (SI, ECI).

    Use ``from_impulses``. Fields: the inputs (states at t = 0, impulse times [s], signed tangential
    Delta v [m/s], mu, floor radius [m]) and the derived states just before/after each impulse (N, 6).
    """

    servicer_rv0: np.ndarray
    target_rv0: np.ndarray
    impulse_times: np.ndarray
    delta_v_tangential: np.ndarray
    mu: float
    floor_radius: float
    plane: OrbitPlane
    states_before: np.ndarray
    states_after: np.ndarray
    constants_name: str = 'custom'

    # --- construction -------------------------------------------------------------------------------
    @classmethod
    def from_impulses(cls, servicer_rv0, target_rv0, impulse_times, delta_v_tangential,
                      constants: EarthConstants = STANDARD, floor_altitude=DEFAULT_FLOOR_ALTITUDE_M,
                      enforce_floor=True):
        """Fly the impulses: coast (Kepler) to t_i, add delta_v_tangential[i] along the velocity, repeat.

        servicer_rv0, target_rv0: ECI states at t = 0 [m, m/s] (coplanar); impulse_times: t_1 < ... < t_N
        [s], t_1 >= 0; delta_v_tangential [m/s] (N,), signed (negative = braking). floor_altitude [m] above
        the equatorial radius 6378.137 km. Raises ReferenceRefused if an orbit flown (1..N+1) has its
        perigee below the floor (unless enforce_floor=False, for analysing a refused reference).
        """
        servicer_rv0 = _check_state(servicer_rv0, 'servicer_rv0')
        target_rv0 = _check_state(target_rv0, 'target_rv0')
        el.check_cartesian(servicer_rv0, constants.mu, 'servicer_rv0')
        el.check_cartesian(target_rv0, constants.mu, 'target_rv0')
        times = np.atleast_1d(as_finite(impulse_times, 'impulse_times'))
        dv = np.atleast_1d(as_finite(delta_v_tangential, 'delta_v_tangential'))
        if times.ndim != 1 or times.size < 1 or dv.shape != times.shape:
            raise ValueError(f'impulse_times and delta_v_tangential must be 1-D of equal length N >= 1, '
                             f'got {times.shape} and {dv.shape}')
        if times[0] < 0 or np.any(np.diff(times) <= 0):
            raise ValueError('impulse_times must be increasing and >= 0 [s]')
        floor_altitude = float(as_finite(floor_altitude, 'floor_altitude'))
        plane = check_coplanar(servicer_rv0, target_rv0)
        before, after = [], []
        state, t_prev = servicer_rv0, 0.0
        for t_i, dv_i in zip(times, dv):
            state = kepler_propagate(state, t_i - t_prev, constants.mu)
            before.append(state)
            speed = np.linalg.norm(state[3:])
            if speed + dv_i <= 0:
                raise ReferenceRefused(f'delta_v_tangential: impulse at t = {t_i:.6g} s reverses the velocity')
            state = np.concatenate([state[:3], state[3:] * (1.0 + dv_i / speed)])
            after.append(state)
            t_prev = t_i
        reference = cls(servicer_rv0=servicer_rv0, target_rv0=target_rv0, impulse_times=times,
                        delta_v_tangential=dv, mu=constants.mu,
                        floor_radius=EQUATORIAL_RADIUS_M + floor_altitude, plane=plane,
                        states_before=np.stack(before), states_after=np.stack(after),
                        constants_name=constants.name)
        if enforce_floor:
            reference.check_floor()
        return reference

    # --- the reference signals ------------------------------------------------------------------------
    @property
    def n_impulses(self) -> int:
        return int(self.impulse_times.size)

    @property
    def transfer_time(self) -> float:
        """t_f = t_N [s], the time of the last impulse (rendezvous)."""
        return float(self.impulse_times[-1])

    @property
    def coast_durations(self) -> np.ndarray:
        """T_i [s] (N,): time on orbit i before impulse i (T_1 from t = 0)."""
        return np.diff(np.concatenate([[0.0], self.impulse_times]))

    @property
    def impulses(self) -> ImpulseSchedule:
        """u_d: impulse times [s] (N,) and ECI Delta v vectors [m/s] (N, 3)."""
        return ImpulseSchedule(self.impulse_times.copy(), self.states_after[:, 3:] - self.states_before[:, 3:])

    def burn_accelerations(self, burn_duration):
        """u_d = Delta v / Delta t_burn [m/s^2] (N, 3) in ECI (Section 4, item (iv)); burn_duration [s] > 0."""
        burn_duration = float(as_finite(burn_duration, 'burn_duration'))
        if not burn_duration > 0:
            raise ValueError(f'burn_duration must be > 0 [s], got {burn_duration}')
        return self.impulses.delta_v / burn_duration

    @property
    def total_delta_v(self) -> float:
        """sum |Delta v_i| [m/s]."""
        return float(np.sum(np.abs(self.delta_v_tangential)))

    def state(self, t):
        """X_d(t): ECI state(s) [m, m/s] (..., 6) at times t [s] >= 0 (any shape).

        Right-continuous: at t = t_i the state after impulse i. For t > t_f it follows the orbit
        entered at the last impulse (the target's, for a designed reference).
        """
        t = as_finite(t, 't')
        if np.any(t < 0):
            raise ValueError('t must be >= 0 [s] (the reference starts at t = 0)')
        starts = np.concatenate([[0.0], self.impulse_times])
        index = np.searchsorted(starts, t, side='right') - 1
        # kepler_propagate from each segment's start, with the segments' elements converted once
        # (the same numbers: the GA asks for thousands of states per generation).
        x = np.take(self._segment_elements, index, axis=0)     # a copy, also for a scalar t
        x[..., 5] = x[..., 5] + np.sqrt(self.mu / x[..., 0] ** 3) * (t - starts[index])
        return el.equinoctial_to_cartesian(x, self.mu)

    @functools.cached_property
    def _segment_elements(self):
        """Equinoctial elements (N+1, 6) of orbits 1..N+1 at their starts (t = 0, then each impulse)."""
        return el.cartesian_to_equinoctial(self.orbit_states(), self.mu)

    def target_state(self, t):
        """The target's two-body ECI state(s) (..., 6) at times t [s]."""
        t = as_finite(t, 't')
        return kepler_propagate(np.broadcast_to(self.target_rv0, t.shape + (6,)), t, self.mu)

    # --- checks and descriptions ------------------------------------------------------------------------
    def orbit_states(self):
        """One ECI state (N+1, 6) on each orbit 1..N+1: the start, then just after each impulse."""
        return np.concatenate([self.servicer_rv0[None], self.states_after])

    def orbits(self):
        """Planar elements of orbits 1..N+1 (dict of (N+1,) arrays, see ``twobody.planar_elements``)."""
        return planar_elements(self.orbit_states(), self.plane, self.mu)

    def perigee_radii(self):
        """Perigee radius [m] (N+1,) of orbits 1..N+1."""
        return perigee_radius(self.orbit_states(), self.mu)

    def arc_min_radii(self):
        """Smallest radius [m] (N,) reached on each coast arc 1..N (perigee if the arc passes it)."""
        starts = np.concatenate([[0.0], self.impulse_times[:-1]])
        states = self.orbit_states()[:-1]
        coe = el.cartesian_to_classical(states, self.mu)
        period = 2 * np.pi * np.sqrt(coe[:, 0] ** 3 / self.mu)
        # Mean anomaly at the arc's start in [0, 2 pi): the arc passes perigee when it gets to 2 pi.
        passes = coe[:, 5] + 2 * np.pi * (self.impulse_times - starts) / period >= 2 * np.pi
        ends = np.linalg.norm(self.states_before[:, :3], axis=-1)
        begins = np.linalg.norm(states[:, :3], axis=-1)
        return np.where(passes, perigee_radius(states, self.mu), np.minimum(begins, ends))

    def check_floor(self):
        """Raise ReferenceRefused naming the first orbit whose perigee is below ``floor_radius``."""
        perigees = self.perigee_radii()
        arc_min = np.concatenate([self.arc_min_radii(), [np.inf]])
        for k, (r_p, r_arc) in enumerate(zip(perigees, arc_min), start=1):
            if r_p < self.floor_radius:
                when = ('after the last impulse' if k == self.n_impulses + 1 else
                        f'before impulse {k} (t = {self.impulse_times[k - 1]:.1f} s)')
                flown = (f'its flown arc goes down to {r_arc / 1e3:.1f} km' if np.isfinite(r_arc)
                         else 'it is flown indefinitely')
                raise ReferenceRefused(
                    f'reference refused: orbit {k} ({when}) has its perigee at radius {r_p / 1e3:.1f} km '
                    f'(altitude {(r_p - EQUATORIAL_RADIUS_M) / 1e3:.1f} km over the equatorial radius), below the '
                    f'floor of {(self.floor_radius - EQUATORIAL_RADIUS_M) / 1e3:.1f} km ({flown})')

    def rendezvous_error(self):
        """(position miss [m], velocity mismatch [m/s]) of the servicer against the target just after t_f."""
        servicer = self.states_after[-1]
        target = self.target_state(self.transfer_time)
        return float(np.linalg.norm(servicer[:3] - target[:3])), float(np.linalg.norm(servicer[3:] - target[3:]))

    def impulse_angles(self):
        """theta_i [rad] (N,): polar angle (argument of latitude) of each impulse in the orbit plane."""
        return self.plane.polar_angle(self.states_before)

    def tangency_residuals(self):
        """(14) [-] and (15) [m] (N,) each, evaluated with the orbits' planar elements in the paper's convention."""
        orbits = self.orbits()
        theta = self.impulse_angles()
        a, e, w = orbits['a'], orbits['e'], orbits['omega_paper']
        return smooth.tangency_residuals(a[:-1], e[:-1], w[:-1], a[1:], e[1:], w[1:], theta)

    def summary(self) -> dict:
        """Plain-number description (SI) for reports and results files."""
        orbits = self.orbits()
        miss, speed_mismatch = self.rendezvous_error()
        return dict(
            n_impulses=self.n_impulses, constants=self.constants_name, mu=self.mu,
            floor_radius_m=self.floor_radius, transfer_time_s=self.transfer_time,
            impulse_times_s=self.impulse_times.tolist(), coast_durations_s=self.coast_durations.tolist(),
            delta_v_mps=self.delta_v_tangential.tolist(), total_delta_v_mps=self.total_delta_v,
            impulse_theta_rad=self.impulse_angles().tolist(),
            orbit_a_m=orbits['a'].tolist(), orbit_e=orbits['e'].tolist(),
            orbit_argp_rad=orbits['argp'].tolist(), orbit_omega_paper_rad=orbits['omega_paper'].tolist(),
            orbit_perigee_radius_m=self.perigee_radii().tolist(),
            rendezvous_miss_m=miss, rendezvous_speed_mismatch_mps=speed_mismatch,
            delta_v_eci_mps=self.impulses.delta_v.tolist(),
            servicer_rv0=self.servicer_rv0.tolist(), target_rv0=self.target_rv0.tolist(),
        )

    @classmethod
    def from_summary(cls, summary: dict, constants: EarthConstants = STANDARD):
        """Rebuild a reference from ``summary()`` (e.g. a saved reference.json); ``constants`` must match its mu."""
        if summary.get('mu') != constants.mu:
            raise ValueError(f"summary: mu {summary.get('mu')!r} does not match constants {constants.name!r} "
                             f'({constants.mu!r})')
        return cls.from_impulses(summary['servicer_rv0'], summary['target_rv0'], summary['impulse_times_s'],
                                 summary['delta_v_mps'], constants,
                                 floor_altitude=summary['floor_radius_m'] - EQUATORIAL_RADIUS_M)
