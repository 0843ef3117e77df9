"""Online design of the smooth N-impulse chasing reference (Section 3, (14)-(16)) from the states of the moment.

The mission designs the reference when the servicer's detumbling ends, from the servicer's and the
target's states published then: any phase angle, and orbit planes that differential J2 precession
has tilted apart by a small angle. ``design_online`` handles both on top of ``design``:

- **Plane.** The design is planar (the paper's class of trajectories). The servicer's state is
  rotated into the target's orbit plane about the line of nodes between the two planes, by the angle
  between the orbit normals. A rotation keeps the radius, the speed, the flight-path angle and the
  in-plane angle from the line of nodes exactly, so the in-plane problem is the servicer's own
  orbit, laid into the target's plane. The reference is built on that projected state
  (``reference.servicer_rv0``); what the projection left out (``out_of_plane_*``) is for the NMPC's
  3-D corrections to fly out. Beyond ``coplanar_tolerance_rad`` the design is refused.
- **Transfer time.** The least total Delta v (sum |Delta v_i|, (17)) over transfer times in
  [lower bound, max_transfer_time], every perigee above the floor: a descending grid of transfer
  times, each solved (``design.solve_from_starts``) from its neighbour's converged design
  (continuation, ``design.guess_from_reference``) and from phasing starts (below), then a
  parabolic refinement around the best grid point. Tangency (14)-(15) holds by construction (every
  impulse along the velocity), the chasing condition (16) as position and velocity equality with
  the target at t_f under correct Kepler timing (``design``).
- **Phasing starts** (N >= 4): a circular-orbit estimate of a Hohmann transfer down (or up) to a
  phasing orbit of radius r_p, N - 3 coasts on it, and a Hohmann transfer to the target's orbit,
  with r_p solved so that the servicer arrives with the target after k whole extra revolutions of
  the angle gap; the cheapest few (k, r_p) by estimated Delta v are tried. Without them, phases
  far from the example's 90 degrees find no start that converges.

Deterministic: no clock, no random state beyond ``design``'s seeded starts; same inputs, same output.
SI units, ECI frame. Cost (N = 5, the example's orbits, max_transfer_time 12,000 s, 11-12 transfer
times): 1.0-4.8 s of CPU on one core over 12 phase angles; the caller times it (not in the output).
Designs within DELTA_V_TIE_MPS of the least Delta v count as equal and the shortest transfer time
among them is chosen (the Delta v can be flat over thousands of seconds of t_f).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.optimize import brentq

from ..orbit import elements as el
from ..orbit._checks import as_finite
from ..orbit.constants import STANDARD, EarthConstants
from . import design
from .design import DesignGuess, ReferenceDesignError
from .trajectory import DEFAULT_FLOOR_ALTITUDE_M, SmoothReference, _check_state
from .twobody import OrbitPlane, semi_major_axis

DEFAULT_COPLANAR_TOLERANCE_RAD = 1e-2   # ~0.57 deg: ~70 km out of plane at 7000 km, ~130 m/s of plane change
GRID_STEP_S = 1000.0                    # [s] the transfer-time grid's spacing (at most)
PHASING_STARTS = 2                      # phasing starts tried per grid point (the cheapest estimates)
PHASING_ALTITUDE_MARGIN_M = 20e3        # lowest phasing orbit: this far above the floor
SCAN_FTOL = 1e-8                        # [km/s] SLSQP tolerance while scanning; the chosen design is polished at 1e-12
DELTA_V_TIE_MPS = 0.5                   # [m/s] designs this close to the least Delta v count as equal: the shortest wins        # lowest phasing orbit: this far above the floor


@dataclasses.dataclass(frozen=True)
class ScanPoint:
    """One transfer time tried: t_f [s], total Delta v [m/s] of its design or None, the start that won
    (or ''), why it failed ('' if it did not), and the stage ('grid' or 'refine')."""

    transfer_time_s: float
    total_delta_v_mps: float | None
    start: str
    reason: str
    stage: str


@dataclasses.dataclass(frozen=True, eq=False)
class OnlineDesign:
    """The least-Delta-v reference up to the max transfer time, from the states at its t = 0 (SI, ECI).

    reference: the SmoothReference (t = 0 the moment of the given states; built on the projected
    servicer state); transfer_time_s, total_delta_v_mps: its t_f [s] and sum |Delta v_i| [m/s];
    phase_angle_rad: how far the target leads the (projected) servicer along the orbit, in [0, 2 pi);
    out_of_plane_angle_rad: angle between the two orbit normals; out_of_plane_position_m,
    out_of_plane_velocity_mps: the servicer's distance [m] and speed [m/s] normal to the target's plane;
    projection_residual_position_m, projection_residual_velocity_mps: |given - projected| servicer
    position [m] and velocity [m/s]; plane_change_delta_v_mps: 2 v sin(angle / 2), the cost of turning
    the servicer's plane at the line of nodes [m/s] (not in the reference); servicer_rv: the given
    servicer state (6,); max_transfer_time_s; scan: the ScanPoints tried, in order.
    """

    reference: SmoothReference
    transfer_time_s: float
    total_delta_v_mps: float
    phase_angle_rad: float
    out_of_plane_angle_rad: float
    out_of_plane_position_m: float
    out_of_plane_velocity_mps: float
    projection_residual_position_m: float
    projection_residual_velocity_mps: float
    plane_change_delta_v_mps: float
    servicer_rv: np.ndarray
    max_transfer_time_s: float
    scan: tuple

    def summary(self) -> dict:
        """Plain numbers for logs and results files (SI); the reference's own summary under 'reference'."""
        return dict(
            transfer_time_s=self.transfer_time_s, total_delta_v_mps=self.total_delta_v_mps,
            max_transfer_time_s=self.max_transfer_time_s, phase_angle_rad=self.phase_angle_rad,
            out_of_plane_angle_rad=self.out_of_plane_angle_rad,
            out_of_plane_position_m=self.out_of_plane_position_m,
            out_of_plane_velocity_mps=self.out_of_plane_velocity_mps,
            projection_residual_position_m=self.projection_residual_position_m,
            projection_residual_velocity_mps=self.projection_residual_velocity_mps,
            plane_change_delta_v_mps=self.plane_change_delta_v_mps,
            servicer_rv=self.servicer_rv.tolist(),
            scan=[dataclasses.asdict(point) for point in self.scan],
            reference=self.reference.summary(),
        )


# --- the plane ------------------------------------------------------------------------------------------
def rotate_into_plane(rv, plane: OrbitPlane):
    """The state rv (6,) rotated about the line of nodes between its orbit plane and ``plane`` into ``plane``.

    Returns (rotated state (6,), angle between the orbit normals [rad]). The rotation (Rodrigues, axis
    n_rv x n_plane) maps the orbit normal of rv onto plane.normal and keeps |r|, |v|, r.v and the
    angle from the line of nodes; for parallel normals the state is returned unchanged.
    """
    h = np.cross(rv[:3], rv[3:])
    normal = h / np.linalg.norm(h)
    axis = np.cross(normal, plane.normal)
    sin_angle = float(np.linalg.norm(axis))
    cos_angle = float(np.clip(normal @ plane.normal, -1.0, 1.0))
    angle = math.atan2(sin_angle, cos_angle)
    if sin_angle == 0.0:
        return rv.copy(), angle
    k = axis / sin_angle
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    rotation = np.eye(3) + sin_angle * cross + (1.0 - cos_angle) * cross @ cross
    return np.concatenate([rotation @ rv[:3], rotation @ rv[3:]]), angle


# --- phasing starts -------------------------------------------------------------------------------------
def _hohmann_delta_v(mu, r_1, r_2):
    """sum of the two impulses [m/s] of a Hohmann transfer between circular orbits of radii r_1, r_2 [m]."""
    a = 0.5 * (r_1 + r_2)
    return (abs(math.sqrt(mu / r_1) * (math.sqrt(r_2 / a) - 1.0))
            + abs(math.sqrt(mu / r_2) * (1.0 - math.sqrt(r_1 / a))))


def phasing_guesses(problem, phase_angle, count=PHASING_STARTS):
    """Up to ``count`` phasing starts (DesignGuess) for N >= 4, cheapest estimated Delta v first.

    Circular-orbit model: first coast min_coast, Hohmann half-ellipse from a_S to r_p, N - 3 equal
    coasts on the circle r_p (total tau), Hohmann half-ellipse from r_p to a_T, so that
    n_S T_1 + 2 pi + n_p tau - n_T t_f - phase = 2 pi k. phase_angle [rad]: target ahead of the servicer.
    """
    n = problem.n
    if n < 4:
        return []
    mu, t_f = problem.mu, problem.transfer_time
    a_s, a_t = problem.a_endpoints
    n_s, n_t = math.sqrt(mu / a_s ** 3), math.sqrt(mu / a_t ** 3)
    t_1 = problem.min_coast

    def half_period(a):
        return math.pi * math.sqrt(a ** 3 / mu)

    def tau(r_p):
        return t_f - t_1 - half_period(0.5 * (a_s + r_p)) - half_period(0.5 * (r_p + a_t))

    def gap(r_p):    # decreasing in r_p
        return n_s * t_1 + 2 * math.pi + math.sqrt(mu / r_p ** 3) * tau(r_p) - n_t * t_f - phase_angle

    r_lo = problem.floor_radius + PHASING_ALTITUDE_MARGIN_M
    r_hi = problem.a_bounds[1]
    least_tau = (n - 3) * problem.min_coast
    if tau(r_lo) < least_tau:
        return []
    if tau(r_hi) < least_tau:       # the longest half-ellipses that still leave the phasing coasts
        r_hi = brentq(lambda r: tau(r) - least_tau, r_lo, r_hi, xtol=1.0)
    candidates = []
    for k in range(math.ceil(gap(r_hi) / (2 * math.pi)), math.floor(gap(r_lo) / (2 * math.pi)) + 1):
        r_p = brentq(lambda r: gap(r) - 2 * math.pi * k, r_lo, r_hi, xtol=1.0)
        cost = _hohmann_delta_v(mu, a_s, r_p) + _hohmann_delta_v(mu, r_p, a_t)
        coasts = np.concatenate([[t_1, half_period(0.5 * (a_s + r_p))], np.full(n - 3, tau(r_p) / (n - 3)),
                                 [half_period(0.5 * (r_p + a_t))]])
        semi = np.concatenate([[0.5 * (a_s + r_p)], np.full(n - 3, r_p), [0.5 * (r_p + a_t)]])
        candidates.append((cost, DesignGuess(coasts, semi, f'phasing-k{k}')))
    candidates.sort(key=lambda item: item[0])
    return [guess for _, guess in candidates[:count]]


# --- the design -----------------------------------------------------------------------------------------
def design_online(servicer_rv, target_rv, *, max_transfer_time, n_impulses=5, constants: EarthConstants = STANDARD,
                  floor_altitude=DEFAULT_FLOOR_ALTITUDE_M, min_coast=60.0,
                  coplanar_tolerance_rad=DEFAULT_COPLANAR_TOLERANCE_RAD, min_transfer_time=None,
                  grid_step=GRID_STEP_S, refine_steps=3, max_iter=100, scan_ftol=SCAN_FTOL,
                  delta_v_tie_mps=DELTA_V_TIE_MPS) -> OnlineDesign:
    """Least-total-Delta-v smooth N-impulse reference with t_f <= max_transfer_time, from states at t = 0.

    servicer_rv, target_rv: ECI states [m, m/s] (6,) at the moment of design (t = 0 of the reference);
    their orbit planes may differ by up to coplanar_tolerance_rad [rad] (the servicer is rotated into
    the target's plane, see the module docstring). max_transfer_time [s]: latest rendezvous;
    min_transfer_time [s]: the grid's lower end (default: half the target's period, the shortest
    Hohmann-like transfer, but at least N * min_coast); grid_step [s]: grid spacing at most;
    refine_steps: parabolic refinements around the best grid point; n_impulses N >= 2; floor_altitude
    [m] above the equatorial radius for every perigee; min_coast [s] between impulses; max_iter per
    SLSQP solve. Each design meets (14)-(15) by construction and (16) to design's tolerances (1 m,
    1 mm/s under two-body motion).

    Returns an OnlineDesign. Raises ValueError for bad input, ReferenceDesignError (a ReferenceRefused,
    hence a ValueError) when the planes differ by more than the tolerance (naming both angles) or when
    no transfer time up to max_transfer_time gives a design (naming the phase angle, the least miss
    reached and the max transfer time).
    """
    servicer_rv = _check_state(servicer_rv, 'servicer_rv')
    target_rv = _check_state(target_rv, 'target_rv')
    mu = constants.mu
    el.check_cartesian(servicer_rv, mu, 'servicer_rv')
    el.check_cartesian(target_rv, mu, 'target_rv')
    max_transfer_time = float(as_finite(max_transfer_time, 'max_transfer_time'))
    coplanar_tolerance_rad = float(as_finite(coplanar_tolerance_rad, 'coplanar_tolerance_rad'))
    grid_step = float(as_finite(grid_step, 'grid_step'))
    if not grid_step > 0:
        raise ValueError(f'grid_step must be > 0 [s], got {grid_step}')
    if not 0 <= coplanar_tolerance_rad < np.pi / 2:
        raise ValueError(f'coplanar_tolerance_rad must be in [0, pi/2), got {coplanar_tolerance_rad}')

    plane = OrbitPlane.from_state(target_rv)
    projected, angle = rotate_into_plane(servicer_rv, plane)
    if not angle <= coplanar_tolerance_rad:
        raise ReferenceDesignError(
            f'servicer_rv: its orbit plane is {np.degrees(angle):.4g} deg ({angle:.3g} rad) from the target\'s, '
            f'beyond the coplanar tolerance of {np.degrees(coplanar_tolerance_rad):.4g} deg '
            f'({coplanar_tolerance_rad:.3g} rad); the design is planar, a plane change must come first')
    phase = float(el.wrap_to_2pi(plane.polar_angle(target_rv) - plane.polar_angle(projected)))

    period_t = 2 * np.pi * math.sqrt(float(semi_major_axis(target_rv, mu)) ** 3 / mu)
    least = n_impulses * float(as_finite(min_coast, 'min_coast'))
    lower = (max(0.5 * period_t, 1.01 * least) if min_transfer_time is None
             else float(as_finite(min_transfer_time, 'min_transfer_time')))
    lower = min(lower, max_transfer_time)
    count = max(1, int(math.ceil((max_transfer_time - lower) / grid_step - 1e-9)) + 1)
    grid = np.linspace(max_transfer_time, lower, count) if count > 1 else np.array([max_transfer_time])

    def problem_at(t_f):
        return design.make_problem(projected, target_rv, n_impulses=n_impulses, transfer_time=float(t_f),
                                   constants=constants, floor_altitude=floor_altitude, min_coast=min_coast)

    scan, designs, least_miss = [], {}, np.inf

    def attempt(t_f, starts_from, stage, ftol=scan_ftol, iterations=max_iter):
        nonlocal least_miss
        problem = problem_at(t_f)
        starts = starts_from(problem)
        best, log, miss = design.solve_from_starts(problem, starts, max_iter=iterations, ftol=ftol)
        least_miss = min(least_miss, miss)
        if best is None:
            reasons = '; '.join(f'{name}: {message}' for name, _, message in log) or 'no start'
            scan.append(ScanPoint(float(t_f), None, '', reasons, stage))
        else:
            winner = min((entry for entry in log if entry[1] is not None), key=lambda entry: entry[1])[0]
            scan.append(ScanPoint(float(t_f), best.total_delta_v, winner, '', stage))
            designs[float(t_f)] = best
        return best

    previous = None
    for t_f in grid:
        def starts(problem, previous=previous):
            out = [design.guess_from_reference(previous, 'continued')] if previous is not None else []
            out += phasing_guesses(problem, phase)
            if previous is None:
                out += design._structured_guesses(problem)
            return out
        found = attempt(t_f, starts, 'grid')
        if found is not None:
            previous = found

    if not designs:
        reached = (f'the least miss reached with every perigee above the floor was {least_miss / 1e3:.1f} km'
                   if np.isfinite(least_miss) else 'no start kept every perigee above the floor')
        raise ReferenceDesignError(
            f'no smooth {n_impulses}-impulse reference with t_f <= {max_transfer_time:.0f} s (tried '
            f'{len(grid)} transfer times from {lower:.0f} s) meets the target, which leads the servicer by '
            f'{np.degrees(phase):.1f} deg, with every perigee above {floor_altitude / 1e3:.0f} km; {reached}. '
            f'Allow a longer max_transfer_time (or a lower floor)')

    # Parabolic refinement about the best grid point, bracketed by its grid neighbours.
    for _ in range(refine_steps):
        times = np.array(sorted(designs))
        values = np.array([designs[t].total_delta_v for t in times])
        best_index = int(np.argmin(values))
        t_best = times[best_index]
        if best_index == 0 or best_index == times.size - 1:
            break                                  # at an end of the interval: the end is the optimum found
        t_a, t_c = times[best_index - 1], times[best_index + 1]
        v_a, v_b, v_c = values[best_index - 1], values[best_index], values[best_index + 1]
        denominator = (t_best - t_a) * (v_b - v_c) - (t_best - t_c) * (v_b - v_a)
        if denominator == 0:
            break
        t_new = t_best - 0.5 * ((t_best - t_a) ** 2 * (v_b - v_c) - (t_best - t_c) ** 2 * (v_b - v_a)) / denominator
        t_new = float(np.clip(t_new, t_a + 0.1 * (t_best - t_a), t_c - 0.1 * (t_c - t_best)))
        if any(abs(t_new - point.transfer_time_s) < 1.0 for point in scan):
            break
        nearest = designs[t_best]
        attempt(t_new, lambda problem, nearest=nearest: [design.guess_from_reference(nearest, 'refined')], 'refine')

    least_dv = min(d.total_delta_v for d in designs.values())
    t_chosen = min(t for t, d in designs.items() if d.total_delta_v <= least_dv + delta_v_tie_mps)
    chosen = designs[t_chosen]
    # Polish the chosen transfer time with design's own tolerances, from its scanned design.
    polished = attempt(t_chosen, lambda problem: [design.guess_from_reference(chosen, 'polished')], 'polish',
                       ftol=1e-12, iterations=200)
    reference = polished if polished is not None and polished.total_delta_v <= chosen.total_delta_v else chosen
    residual = servicer_rv - projected
    speed = float(np.linalg.norm(servicer_rv[3:]))
    return OnlineDesign(
        reference=reference, transfer_time_s=reference.transfer_time, total_delta_v_mps=reference.total_delta_v,
        phase_angle_rad=phase, out_of_plane_angle_rad=float(angle),
        out_of_plane_position_m=float(abs(servicer_rv[:3] @ plane.normal)),
        out_of_plane_velocity_mps=float(abs(servicer_rv[3:] @ plane.normal)),
        projection_residual_position_m=float(np.linalg.norm(residual[:3])),
        projection_residual_velocity_mps=float(np.linalg.norm(residual[3:])),
        plane_change_delta_v_mps=2.0 * speed * math.sin(0.5 * angle),
        servicer_rv=servicer_rv, max_transfer_time_s=max_transfer_time, scan=tuple(scan))
