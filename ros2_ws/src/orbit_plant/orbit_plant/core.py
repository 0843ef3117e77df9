"""The orbit plant's ROS-free core: truth-model stepping, finite burns, disturbance, command checks (SI).

One ``OrbitPlant`` propagates every spacecraft of the simulation as one batch (n, 6) of Cartesian
ECI states [m, m/s]. Time is integer nanoseconds (the sim clock's), so that burn and segment
boundaries are exact.

Truth models (``PlantConfig.truth_model``):

- ``'cowell'`` (default): point mass + J2 on the Cartesian state (``gnc_core.orbit.cowell``),
  fixed-step RK4 with steps no longer than ``integration_step_s``;
- ``'paper'``: the paper's plant, mean equinoctial elements under the exact mean secular J2
  solution (11), published through the mean -> osculating map of Appendix A (long- + short-
  periodic, ``model='appendix_a'``, with the errata's corrections). An acceleration (burn,
  disturbance) acts on the osculating state, where it physically acts: over each step of
  length h <= ``integration_step_s`` it is applied as kick(h/2) - drift(h) - kick(h/2), each kick
  changing the osculating velocity and re-mapping to mean elements (the errata: B applied to mean
  elements drifts). Kick-drift-kick is exact for a constant acceleration without gravity
  gradient; with it the error is O(h^3 grad(g) |a|).

Accelerations are piecewise constant, and the integration is split exactly at every change:

- a finite burn: constant acceleration delta_v / duration over [start, start + duration);
- the bounded random disturbance (the paper's "bounded random acceleration one order of
  magnitude below J2"): piecewise constant in ECI over segments [t0 + k T_d, t0 + (k+1) T_d),
  drawn uniformly in the ball of radius ``disturbance_fraction_of_j2 * |a_J2(r(t_k))|`` (the J2
  part of gravity at the segment's start), from a named stream per spacecraft
  (``numpy.random.default_rng([seed, crc32(name)])``), one draw per segment in order. Under the
  'paper' model each segment's disturbance is flown as one impulse a_k T_d at the segment's
  midpoint (bound from the state there): one osculating re-map per segment instead of two per
  tick; the position error of that against a constant a_k is about |a_k| T_d^2 / 8 (1 cm at
  1e-3 m/s^2 and 10 s), far below the disturbance's own effect.

So the trajectory does not depend on when the ticks fall (only on the RK4 sub-step pattern, at
the integration-error level: below a millimetre over an orbit at 5 s steps).

Commands (``schedule``): rejected with ``CommandRejected`` (the node logs it; no thrust) when the
spacecraft is unknown, a value is NaN/Inf, the duration is not > 0, the burn starts before the
plant's current time (it was already integrated past: a command must arrive before the tick
that integrates over its start), the delta-v is above the spacecraft's per-burn limit, the
acceleration is above the thrust limit, or the burn overlaps one already scheduled for that
spacecraft.

Spacecraft configuration (``SpacecraftConfig``: ``thrust_n``, ``mass_kg`` (wet, at the start),
``isp_s``, ``propellant_kg``; defaults: the NMPC paper's servicer, T = 10 kN, Isp = 300 s and the
354 kg its (24) implies, with 220 kg of propellant) gives the two physical limits, on by default,
computed by ``gnc_core.propulsion.Propulsion`` (the same code guidance plans its impulses with, from
its onboard model of the spacecraft; a value within 1e-9 relative of a limit is at it, so a burn
planned exactly at the limit is flown):

- per-burn delta-v (``delta_v_limit = 'propellant'``): the rocket equation over the propellant
  left, dv_max = Isp g0 ln(m / m_dry) with m = m_dry + the propellant left when the burn starts.
  The propellant is accounted whether or not ``model_mass`` is on: every burn flown or already
  scheduled uses Isp g0 ln of its mass ratio, so dv_max = Isp g0 ln(m0 / m_dry) - (sum of |dv|
  flown and scheduled). The defaults give 2,858 m/s in all (the paper's own flight: 2.56 km/s);
- thrust (``thrust_limit = 'thrust'``): the burn is flown at constant acceleration |dv| / duration,
  so its thrust is largest at its start: m(start) |dv| / duration <= thrust_n (m(start) is the
  mass at the start with ``model_mass``, else the initial mass: the heaviest, so the strictest).
  The defaults allow 28.2 m/s^2 (847 m/s in a 30 s burn). ``'acceleration'`` checks
  ``max_acceleration_mps2`` instead; ``'none'`` checks nothing.

End conditions (``end_condition``): after each step, a spacecraft below ``impact_altitude_m``
(|r| - the equatorial radius; default 100 km, the Karman line: there is no drag in the truth, so
below it the truth model is no longer valid, and guidance's designs keep perigees >= 150 km) or on
an escape (specific orbital energy v^2/2 - mu/|r| >= 0) ends the simulation: the node stops
stepping and exits (``orbit_plant.node.EXIT_END_CONDITION``).

Mass (optional, ``model_mass``): during a burn of acceleration |a| the mass follows
m' = -m |a| / (Isp g0), so m = m0 exp(-|a| t / (Isp g0)) and a burn of delta-v |dv| ends with
m0 exp(-|dv| / (Isp g0)), the rocket equation behind (24). The commanded delta-v is flown as
constant acceleration as the message says (the thrust falls with the mass).
"""

from __future__ import annotations

import dataclasses
import math
import zlib
from typing import Sequence

import numpy as np

from gnc_core.orbit import cowell, elements, j2_mean, periodic
from gnc_core.orbit.constants import STANDARD, EarthConstants
from gnc_core.propulsion import G0, Propulsion, within

NS_PER_S = 1_000_000_000
EQUATORIAL_RADIUS_M = 6378.137e3  # the surface the perigee must clear (whatever the constant set)
TRUTH_MODELS = ('cowell', 'paper')
THRUST_LIMITS = ('none', 'acceleration', 'thrust')
DELTA_V_LIMITS = ('none', 'propellant')
IMPACT_ALTITUDE_M = 100e3         # default floor [m] above the equatorial radius (the Karman line)
PAPER_MAP = 'appendix_a'
_DEFAULT_PROPULSION = Propulsion()


class CommandRejected(ValueError):
    """An impulse command the plant does not fly; the message says why."""


@dataclasses.dataclass(frozen=True)
class SpacecraftConfig:
    """One spacecraft: name, initial Cartesian ECI state (6,) [m, m/s], disturbance, and its
    propulsion: thrust [N], initial (wet) mass [kg], specific impulse [s], propellant [kg] (of the
    mass), as ``gnc_core.propulsion.Propulsion`` (``propulsion``; its defaults: the NMPC paper's
    servicer, T = 10 kN, Isp = 300 s, the 354 kg that (24) implies, and our 220 kg of propellant)."""

    name: str
    rv0: tuple
    disturbance_fraction_of_j2: float = 0.0
    mass_kg: float = _DEFAULT_PROPULSION.mass_kg
    isp_s: float = _DEFAULT_PROPULSION.isp_s
    thrust_n: float = _DEFAULT_PROPULSION.thrust_n
    propellant_kg: float = _DEFAULT_PROPULSION.propellant_kg

    def __post_init__(self):
        try:
            propulsion = Propulsion(thrust_n=self.thrust_n, mass_kg=self.mass_kg, isp_s=self.isp_s,
                                    propellant_kg=self.propellant_kg)
        except ValueError as exc:
            raise ValueError(f'{self.name}.{exc}') from None
        object.__setattr__(self, '_propulsion', propulsion)

    @property
    def propulsion(self) -> Propulsion:
        """The spacecraft's propulsion (gnc_core.propulsion): the limits of its burns."""
        return self._propulsion

    @property
    def exhaust_velocity_mps(self) -> float:
        """Isp g0 [m/s]."""
        return self.propulsion.exhaust_velocity_mps

    @property
    def dry_mass_kg(self) -> float:
        return self.propulsion.dry_mass_kg

    @property
    def delta_v_capacity_mps(self) -> float:
        """The whole propellant's delta-v, Isp g0 ln(m0 / m_dry) [m/s] (the rocket equation)."""
        return self.propulsion.delta_v_capacity_mps

    @property
    def max_acceleration_mps2(self) -> float:
        """Thrust over the initial mass [m/s^2]: the strictest acceleration limit."""
        return self.propulsion.max_acceleration_mps2

    def describe(self) -> str:
        return f'{self.name}: {self.propulsion.describe()}'


@dataclasses.dataclass(frozen=True)
class PlantConfig:
    spacecraft: tuple            # of SpacecraftConfig
    truth_model: str = 'cowell'
    constants: EarthConstants = STANDARD
    integration_step_s: float = 5.0
    disturbance_interval_s: float = 10.0
    seed: int = 0
    thrust_limit: str = 'thrust'
    max_acceleration_mps2: float = 40.0
    model_mass: bool = False
    delta_v_limit: str = 'propellant'
    impact_altitude_m: float = IMPACT_ALTITUDE_M

    def __post_init__(self):
        if self.truth_model not in TRUTH_MODELS:
            raise ValueError(f'truth_model must be one of {TRUTH_MODELS}, got {self.truth_model!r}')
        if self.thrust_limit not in THRUST_LIMITS:
            raise ValueError(f'thrust_limit must be one of {THRUST_LIMITS}, got {self.thrust_limit!r}')
        if self.delta_v_limit not in DELTA_V_LIMITS:
            raise ValueError(f'delta_v_limit must be one of {DELTA_V_LIMITS}, got {self.delta_v_limit!r}')
        if not (math.isfinite(self.impact_altitude_m) and self.impact_altitude_m >= 0):
            raise ValueError(f'impact_altitude_m must be finite and >= 0, got {self.impact_altitude_m!r}')
        names = [s.name for s in self.spacecraft]
        if not names or len(set(names)) != len(names):
            raise ValueError(f'spacecraft names must be non-empty and unique, got {names!r}')


@dataclasses.dataclass(frozen=True)
class Burn:
    """A scheduled finite burn: constant ECI acceleration over [start_ns, end_ns)."""

    spacecraft: str
    start_ns: int
    end_ns: int
    delta_v: tuple               # [m/s] ECI
    acceleration: tuple          # [m/s^2] ECI

    @property
    def delta_v_norm(self) -> float:
        return math.sqrt(sum(c * c for c in self.delta_v))

    @property
    def duration_s(self) -> float:
        """Duration flown [s]: the scheduled span end_ns - start_ns (the command's duration
        rounded to whole ns)."""
        return (self.end_ns - self.start_ns) / NS_PER_S

    @property
    def flown_delta_v(self) -> tuple:
        """Velocity change the plant flies [m/s, ECI]: acceleration x duration_s. It is the
        commanded delta_v up to the ns rounding of the duration, and what the plant reports on
        ``/<name>/applied_burn``."""
        return tuple(a * self.duration_s for a in self.acceleration)


@dataclasses.dataclass(frozen=True)
class EndCondition:
    """Why the simulation cannot go on: ``kind`` 'impact' or 'escape' of ``spacecraft`` at ``t_ns``."""

    kind: str
    spacecraft: str
    t_ns: int
    altitude_m: float            # |r| - equatorial radius [m]
    energy_jpkg: float           # specific orbital energy v^2/2 - mu/|r| [J/kg]
    floor_m: float               # the impact floor it was checked against [m]

    def describe(self) -> str:
        when = f'at sim time {self.t_ns / NS_PER_S:.3f} s'
        if self.kind == 'impact':
            return (f'{self.spacecraft} hit the Earth {when}: altitude {self.altitude_m / 1e3:.3f} km is below '
                    f'the floor impact_altitude_m = {self.floor_m / 1e3:.3f} km (specific energy '
                    f'{self.energy_jpkg:.6g} J/kg)')
        return (f'{self.spacecraft} escaped {when}: specific orbital energy {self.energy_jpkg:.6g} J/kg >= 0 '
                f'(altitude {self.altitude_m / 1e3:.6g} km)')


def end_condition(names, rv, t_ns: int, constants: EarthConstants = STANDARD,
                  floor_m: float = IMPACT_ALTITUDE_M) -> EndCondition | None:
    """The first spacecraft (in order) below the floor or on an escape, or None.

    rv: (n, 6) Cartesian ECI states [m, m/s]; a non-finite state counts as an escape (it has left
    every orbit the truth can represent)."""
    rv = np.asarray(rv, dtype=float).reshape(-1, 6)
    for name, state in zip(names, rv):
        r = float(np.linalg.norm(state[:3]))
        v = float(np.linalg.norm(state[3:]))
        if not (math.isfinite(r) and math.isfinite(v)) or r == 0.0:
            return EndCondition('escape', name, int(t_ns), math.nan, math.nan, floor_m)
        altitude = r - EQUATORIAL_RADIUS_M
        energy = 0.5 * v * v - constants.mu / r
        if altitude < floor_m:
            return EndCondition('impact', name, int(t_ns), altitude, energy, floor_m)
        if energy >= 0.0:
            return EndCondition('escape', name, int(t_ns), altitude, energy, floor_m)
    return None


def orbit_problems(rv, constants: EarthConstants = STANDARD, surface_m: float = EQUATORIAL_RADIUS_M) -> list[str]:
    """What is wrong with a Cartesian initial state as an orbit (empty list: nothing)."""
    rv = np.asarray(rv, dtype=float)
    if rv.shape != (6,) or not np.all(np.isfinite(rv)):
        return ['the state must be 6 finite numbers']
    r, v = np.linalg.norm(rv[:3]), np.linalg.norm(rv[3:])
    if r == 0:
        return ['the position is zero']
    energy = 0.5 * v * v - constants.mu / r
    if energy >= 0:
        return [f'not a bound orbit (specific energy {energy:.6g} J/kg >= 0: a <= 0 or e >= 1)']
    coe = elements.cartesian_to_classical(rv, constants.mu)
    a, e = float(coe[0]), float(coe[1])
    perigee = a * (1.0 - e)
    if perigee <= surface_m:
        return [f'perigee radius {perigee / 1e3:.3f} km is not above the surface '
                f'({surface_m / 1e3:.3f} km): a = {a / 1e3:.3f} km, e = {e:.6f}']
    return []


def classical_state(a_m, e, i_deg, raan_deg, argp_deg, true_anomaly_deg, constants: EarthConstants = STANDARD):
    """Cartesian ECI state (6,) from classical elements (a [m], angles [deg], true anomaly)."""
    nu = math.radians(true_anomaly_deg)
    mean_anomaly = float(elements.mean_from_true_anomaly(nu, e))
    coe = [a_m, e, math.radians(i_deg), math.radians(raan_deg), math.radians(argp_deg), mean_anomaly]
    return elements.classical_to_cartesian(np.array(coe), constants.mu)


def stream_seed(seed: int, name: str) -> list[int]:
    """Seed of the named random stream of one spacecraft."""
    return [int(seed), zlib.crc32(name.encode('utf-8'))]


class _Disturbance:
    """The piecewise-constant bounded random acceleration of one spacecraft."""

    def __init__(self, seed: int, name: str, fraction: float):
        self.fraction = fraction
        self.rng = np.random.default_rng(stream_seed(seed, name))
        self.index = -1
        self.unit = np.zeros(3)
        self.value = np.zeros(3)

    def enter(self, index: int, r: np.ndarray, constants: EarthConstants) -> None:
        """Draw the segments up to ``index`` (in order) and set the value for segment ``index``."""
        if self.fraction <= 0.0:
            return
        while self.index < index:
            self.index += 1
            direction = self.rng.normal(size=3)
            direction /= np.linalg.norm(direction)
            radius = self.rng.random() ** (1.0 / 3.0)    # uniform in the unit ball
            self.unit = radius * direction
        bound = self.fraction * np.linalg.norm(cowell.j2_acceleration(r, constants, include_point_mass=False))
        self.value = bound * self.unit


class OrbitPlant:
    """All spacecraft's truth states from ``t0_ns`` on; ``step_to`` advances, ``schedule`` adds burns."""

    def __init__(self, config: PlantConfig, t0_ns: int):
        self.config = config
        self.constants = config.constants
        self.names = [s.name for s in config.spacecraft]
        self.index = {n: i for i, n in enumerate(self.names)}
        self.t0_ns = int(t0_ns)
        self.t_ns = int(t0_ns)
        rv0 = np.array([s.rv0 for s in config.spacecraft], dtype=float)
        self.masses = np.array([s.mass_kg for s in config.spacecraft], dtype=float)
        self.isp = np.array([s.isp_s for s in config.spacecraft], dtype=float)
        self.burns: list[Burn] = []
        self.flown_delta_v = np.zeros(len(self.names))   # sum |dv| of burns flown so far [m/s]
        self._disturbances = [_Disturbance(config.seed, s.name, s.disturbance_fraction_of_j2)
                              for s in config.spacecraft]
        self._disturbed = any(s.disturbance_fraction_of_j2 > 0 for s in config.spacecraft)
        self._interval_ns = max(1, round(config.disturbance_interval_s * NS_PER_S))
        self._paper = config.truth_model == 'paper'
        # Cowell: the disturbance is constant over each segment (changes at its boundaries); paper: one
        # impulse a_k T_d at each segment's midpoint (one osculating re-map per segment, not per tick)
        self._disturbance_offset_ns = self._interval_ns // 2 if self._paper else 0
        if self._paper:
            self._mean = periodic.cartesian_to_mean(rv0, self.constants, PAPER_MAP)
            self._rv = periodic.mean_to_cartesian(self._mean, self.constants, PAPER_MAP)
        else:
            self._rv = rv0
        if self._disturbed and not self._paper:
            self._enter_segment(0)

    # -- state ----------------------------------------------------------------------------

    def states(self) -> np.ndarray:
        """Osculating Cartesian ECI states (n, 6) [m, m/s] at ``t_ns``."""
        return self._rv.copy()

    def state(self, name: str) -> np.ndarray:
        return self._rv[self.index[name]].copy()

    def mean_elements(self) -> np.ndarray | None:
        """The paper model's mean equinoctial elements (n, 6) at ``t_ns`` (None for Cowell)."""
        return self._mean.copy() if self._paper else None

    def disturbance(self) -> np.ndarray:
        """Current disturbance accelerations (n, 3) [m/s^2]."""
        return np.array([d.value for d in self._disturbances])

    # -- commands -------------------------------------------------------------------------

    def check_command(self, spacecraft: str, burn_start_ns: int, duration_s: float, delta_v) -> Burn:
        """The Burn a command asks for, or CommandRejected saying why not (nothing is scheduled)."""
        if spacecraft not in self.index:
            raise CommandRejected(f'unknown spacecraft {spacecraft!r} (this plant has {", ".join(self.names)})')
        dv = np.asarray(delta_v, dtype=float)
        if dv.shape != (3,) or not np.all(np.isfinite(dv)):
            raise CommandRejected(f'delta_v_eci_mps must be 3 finite numbers, got {list(np.ravel(dv))!r}')
        if not (isinstance(duration_s, (int, float)) and math.isfinite(duration_s)):
            raise CommandRejected(f'burn_duration_s must be finite, got {duration_s!r}')
        if duration_s <= 0.0:
            raise CommandRejected(f'burn_duration_s must be > 0, got {duration_s!r}')
        if burn_start_ns < self.t_ns:
            raise CommandRejected(
                f'burn_start {burn_start_ns / NS_PER_S:.9f} s is in the past: the plant is at '
                f'{self.t_ns / NS_PER_S:.9f} s (a command must arrive before the tick that integrates over its start)')
        duration_ns = round(duration_s * NS_PER_S)
        if duration_ns <= 0:
            raise CommandRejected(f'burn_duration_s {duration_s!r} is shorter than 1 ns')
        acceleration = dv / duration_s
        accel_norm = float(np.linalg.norm(acceleration))
        sc = self.config.spacecraft[self.index[spacecraft]]
        if self.config.delta_v_limit == 'propellant':
            dv_norm = float(np.linalg.norm(dv))
            dv_max = self.delta_v_left(spacecraft)
            if not within(dv_norm, dv_max):
                left = self.propellant_left(spacecraft)
                raise CommandRejected(
                    f"delta-v {dv_norm:.6g} m/s exceeds the {spacecraft}'s per-burn limit {dv_max:.6g} m/s "
                    f'(the rocket equation over the propellant left, {left:.6g} of {sc.propellant_kg:g} kg: '
                    f'{spacecraft}.mass_kg {sc.mass_kg:g}, {spacecraft}.propellant_kg {sc.propellant_kg:g}, '
                    f'{spacecraft}.isp_s {sc.isp_s:g})')
        limit = self.config.thrust_limit
        if limit == 'acceleration' and accel_norm > self.config.max_acceleration_mps2:
            raise CommandRejected(
                f'acceleration |delta_v|/burn_duration_s = {accel_norm:.6g} m/s^2 is above the limit '
                f'max_acceleration_mps2 = {self.config.max_acceleration_mps2:.6g} m/s^2')
        if limit == 'thrust':
            mass = self.mass_at(spacecraft, burn_start_ns)
            thrust = mass * accel_norm
            if not within(float(np.linalg.norm(dv)), sc.propulsion.thrust_delta_v(duration_s, mass)):
                raise CommandRejected(
                    f"thrust {thrust:.6g} N (acceleration |delta_v|/burn_duration_s {accel_norm:.6g} m/s^2 x mass "
                    f"{mass:.6g} kg) is above the limit: the {spacecraft}'s thrust {spacecraft}.thrust_n = "
                    f'{sc.thrust_n:g} N (at most {sc.thrust_n / mass:.6g} m/s^2, {sc.thrust_n / mass * duration_s:.6g} m/s '
                    f'in {duration_s:g} s)')
        end_ns = burn_start_ns + duration_ns
        for other in self.burns:
            if other.spacecraft == spacecraft and burn_start_ns < other.end_ns and other.start_ns < end_ns:
                raise CommandRejected(
                    f'burn [{burn_start_ns / NS_PER_S:.9f}, {end_ns / NS_PER_S:.9f}) s overlaps the burn already '
                    f'scheduled over [{other.start_ns / NS_PER_S:.9f}, {other.end_ns / NS_PER_S:.9f}) s')
        return Burn(spacecraft, int(burn_start_ns), int(end_ns), tuple(float(c) for c in dv),
                    tuple(float(c) for c in acceleration))

    def schedule(self, spacecraft: str, burn_start_ns: int, duration_s: float, delta_v) -> Burn:
        """Check and schedule a burn; CommandRejected (nothing scheduled) if it is refused."""
        burn = self.check_command(spacecraft, int(burn_start_ns), duration_s, delta_v)
        self.burns.append(burn)
        self.burns.sort(key=lambda b: b.start_ns)
        return burn

    def committed_delta_v(self, spacecraft: str) -> float:
        """|delta-v| flown so far plus that still to fly of the burns scheduled [m/s]."""
        j = self.index[spacecraft]
        todo = 0.0
        for burn in self.burns:
            if burn.spacecraft == spacecraft and burn.end_ns > self.t_ns:
                left_ns = burn.end_ns - max(self.t_ns, burn.start_ns)
                todo += math.sqrt(sum(c * c for c in burn.acceleration)) * left_ns / NS_PER_S
        return float(self.flown_delta_v[j]) + todo

    def delta_v_left(self, spacecraft: str) -> float:
        """The per-burn delta-v limit [m/s]: the rocket equation over the propellant left once the
        burns scheduled are flown, Isp g0 ln(m0 / m_dry) - committed delta-v (>= 0)."""
        sc = self.config.spacecraft[self.index[spacecraft]]
        return sc.propulsion.delta_v_left(self.committed_delta_v(spacecraft))

    def propellant_left(self, spacecraft: str) -> float:
        """Propellant left once the burns scheduled are flown [kg] (the rocket equation)."""
        sc = self.config.spacecraft[self.index[spacecraft]]
        return sc.propulsion.propellant_left(self.committed_delta_v(spacecraft))

    def end_condition(self) -> EndCondition | None:
        """An impact (below ``impact_altitude_m``) or escape of any spacecraft at ``t_ns``, or None."""
        return end_condition(self.names, self._rv, self.t_ns, self.constants, self.config.impact_altitude_m)

    def mass_at(self, spacecraft: str, t_ns: int) -> float:
        """Predicted mass [kg] at t_ns after the burns scheduled before it (constant without ``model_mass``)."""
        j = self.index[spacecraft]
        mass = float(self.masses[j])
        if not self.config.model_mass:
            return mass
        for burn in self.burns:
            if burn.spacecraft != spacecraft or burn.start_ns >= t_ns:
                continue
            done_ns = min(t_ns, burn.end_ns) - max(self.t_ns, burn.start_ns)
            if done_ns > 0:
                accel = math.sqrt(sum(c * c for c in burn.acceleration))
                mass *= math.exp(-accel * done_ns / NS_PER_S / (self.isp[j] * G0))
        return mass

    # -- stepping -------------------------------------------------------------------------

    def _breakpoints(self, t_end_ns: int) -> list[int]:
        points = {t_end_ns}
        for burn in self.burns:
            for t in (burn.start_ns, burn.end_ns):
                if self.t_ns < t < t_end_ns:
                    points.add(t)
        if self._disturbed:
            first = self.t0_ns + self._disturbance_offset_ns
            k = max(0, (self.t_ns - first) // self._interval_ns + 1)
            t = first + k * self._interval_ns
            while t < t_end_ns:
                points.add(t)
                t += self._interval_ns
        return sorted(points)

    def _burn_accelerations(self, t_ns: int) -> np.ndarray:
        acc = np.zeros((len(self.names), 3))
        for burn in self.burns:
            if burn.start_ns <= t_ns < burn.end_ns:
                acc[self.index[burn.spacecraft]] += burn.acceleration
        return acc

    def _enter_segment(self, index: int) -> None:
        for j, disturbance in enumerate(self._disturbances):
            disturbance.enter(index, self._rv[j, :3], self.constants)

    def step_to(self, t_end_ns: int) -> None:
        """Advance every spacecraft to ``t_end_ns`` (>= t_ns), splitting at every burn/segment boundary."""
        t_end_ns = int(t_end_ns)
        if t_end_ns < self.t_ns:
            raise ValueError(f'step_to({t_end_ns}) is before the plant time {self.t_ns} ns')
        for t_next in self._breakpoints(t_end_ns):
            if t_next <= self.t_ns:
                continue
            burn_acc = self._burn_accelerations(self.t_ns)
            acc = burn_acc + self.disturbance() if (self._disturbed and not self._paper) else burn_acc
            span = (t_next - self.t_ns) / NS_PER_S
            self._advance(span, acc)
            if self.config.model_mass:
                accel = np.linalg.norm(burn_acc, axis=-1)
                self.masses = self.masses * np.exp(-accel * span / (self.isp * G0))
            self.flown_delta_v += np.linalg.norm(burn_acc, axis=-1) * span
            self.t_ns = t_next
            since = t_next - self.t0_ns - self._disturbance_offset_ns
            if self._disturbed and since >= 0 and since % self._interval_ns == 0:
                self._enter_segment(since // self._interval_ns)
                if self._paper:
                    self._kick(self.disturbance() * (self._interval_ns / NS_PER_S))
                    self._rv = periodic.mean_to_cartesian(self._mean, self.constants, PAPER_MAP)
        self.burns = [b for b in self.burns if b.end_ns > self.t_ns]

    def _advance(self, span: float, acc: np.ndarray) -> None:
        step = self.config.integration_step_s
        thrusting = bool(np.any(acc != 0.0))
        if not self._paper:
            self._rv = cowell.propagate_rk4(self._rv, [0.0, span], self.constants, step,
                                            acc if thrusting else None)[-1]
            return
        if not thrusting:
            self._mean = j2_mean.propagate_mean(self._mean, span, self.constants)
        else:
            n_sub = max(1, int(math.ceil(span / step - 1e-12)))
            h = span / n_sub
            self._kick(acc * (0.5 * h))
            for sub in range(n_sub):
                self._mean = j2_mean.propagate_mean(self._mean, h, self.constants)
                self._kick(acc * (h if sub < n_sub - 1 else 0.5 * h))
        self._rv = periodic.mean_to_cartesian(self._mean, self.constants, PAPER_MAP)

    def _kick(self, dv: np.ndarray) -> None:
        moved = np.any(dv != 0.0, axis=-1)
        if np.any(moved):
            self._mean[moved] = periodic.apply_impulse_to_mean(self._mean[moved], dv[moved], self.constants, PAPER_MAP)


def coast_reference(rv0: Sequence[float], times_s, constants: EarthConstants = STANDARD, rtol: float = 1e-12):
    """Independent truth: DOP853 (scipy) Cowell propagation of rv0 to ``times_s`` (len, 6), no thrust."""
    return cowell.propagate_dop853(np.asarray(rv0, dtype=float), np.asarray(times_s, dtype=float), constants,
                                   rtol=rtol, atol_position=1e-6)
