"""Physics and control law of the demo graph (no ROS): a body spinning about its z axis.

The plant is a rigid body with one rotational degree of freedom (spin rate ``omega`` about body
z, inertia ``I``) in a magnetic field ``b`` that is constant in body axes, with a seeded random
disturbance torque about z. The controller is a rate-damping magnetorquer law

    m = -k (b x omega) / |b|^2,   each axis clipped to +-limit,

whose torque ``m x b`` about z is ``-k (1 - bz^2/|b|^2) omega`` while unsaturated. The plant
holds each command over a whole step (zero-order hold, torque constant over the step, integrated
exactly), so without disturbance and saturation

    omega_k = omega_0 (1 - a h)^k,   a = k (1 - bz^2/|b|^2) / I,   h = step [s],

which tends to the continuous closed form ``omega_0 exp(-a t)`` as h -> 0.
Units: rad, rad/s, s, T, A m^2, N m, kg m^2.
"""

from __future__ import annotations

import math
import zlib
from dataclasses import dataclass

import numpy as np

NS_PER_S = 1_000_000_000
DISTURBANCE_STREAM = 'disturbance'


@dataclass(frozen=True)
class PlantParams:
    inertia_kgm2: float = 0.002           # about body z [kg m^2]
    initial_rate_radps: float = 0.3       # spin rate at the first tick [rad/s]
    field_body_t: tuple[float, float, float] = (2.0e-5, 1.0e-5, -3.0e-5)   # body axes [T]
    disturbance_torque_std_nm: float = 0.0   # per step, about z [N m]
    seed: int = 0


@dataclass(frozen=True)
class ControllerParams:
    gain: float = 1.0e-4                  # rate-damping gain k [N m s]
    dipole_limit_am2: float = 0.5         # per-axis coil limit [A m^2]


def rng_for(seed: int, stream: str) -> np.random.Generator:
    """Independent, reproducible random stream ``stream`` of ``seed`` (names are stable)."""
    return np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        [int(seed) & 0xFFFFFFFF, zlib.crc32(stream.encode())])))


def cross(a, b) -> tuple[float, float, float]:
    """a x b of two 3-vectors (plain floats: much cheaper than numpy for one vector)."""
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def rate_damping_dipole(omega_body_radps, field_body_t, gain: float,
                        limit_am2: float) -> tuple[list[float], list[bool]]:
    """Commanded dipole [A m^2] (body) and per-axis saturation flags; zero for a zero field."""
    b = field_body_t
    b2 = b[0] * b[0] + b[1] * b[1] + b[2] * b[2]
    if b2 == 0.0:
        return [0.0, 0.0, 0.0], [False, False, False]
    scale = -gain / b2
    raw = [scale * c for c in cross(b, omega_body_radps)]
    dipole = [min(max(r, -limit_am2), limit_am2) for r in raw]
    return dipole, [abs(r) > limit_am2 for r in raw]


def magnetic_torque(dipole_am2, field_body_t) -> tuple[float, float, float]:
    """Torque m x b [N m], body axes."""
    return cross(dipole_am2, field_body_t)


class SpinPlant:
    """State (time, spin angle, spin rate) of the 1-DOF body and its exact ZOH step."""

    def __init__(self, params: PlantParams) -> None:
        self.params = params
        self.t_ns: int | None = None
        self.angle_rad = 0.0
        self.rate_radps = params.initial_rate_radps
        self._rng = rng_for(params.seed, DISTURBANCE_STREAM)

    def start(self, t_ns: int) -> None:
        """The state is the initial one, at sim time ``t_ns``."""
        self.t_ns = t_ns

    def step(self, t_ns: int, dipole_am2) -> None:
        """Integrate to ``t_ns`` holding ``dipole_am2`` (and one disturbance draw) constant."""
        if self.t_ns is None:
            raise RuntimeError('SpinPlant.step before start')
        if t_ns <= self.t_ns:
            raise ValueError(f'cannot step from t={self.t_ns} ns to t={t_ns} ns (not forward)')
        h = (t_ns - self.t_ns) / NS_PER_S
        torque = magnetic_torque(dipole_am2, self.params.field_body_t)[2] + self._disturbance()
        alpha = torque / self.params.inertia_kgm2
        self.angle_rad += self.rate_radps * h + 0.5 * alpha * h * h
        self.rate_radps += alpha * h
        self.t_ns = t_ns

    def _disturbance(self) -> float:
        std = self.params.disturbance_torque_std_nm
        return float(self._rng.normal(0.0, std)) if std > 0.0 else 0.0

    def q_orbit_to_body(self) -> tuple[float, float, float, float]:
        """(x, y, z, w) of the rotation taking orbit-frame vectors into body axes.

        The body is turned by ``angle_rad`` about z from the orbit frame, so a vector's body
        components are those of a rotation by -angle: q = (0, 0, -sin(angle/2), cos(angle/2)).
        """
        half = 0.5 * math.remainder(self.angle_rad, 2.0 * math.pi)
        return 0.0, 0.0, -math.sin(half), math.cos(half)


def decay_rate_per_s(plant: PlantParams, ctrl: ControllerParams) -> float:
    """a = k (1 - bz^2/|b|^2) / I [1/s]: the unsaturated closed-loop decay rate."""
    bx, by, bz = plant.field_body_t
    b2 = bx * bx + by * by + bz * bz
    if b2 == 0.0:
        return 0.0
    return ctrl.gain * (1.0 - bz * bz / b2) / plant.inertia_kgm2


def closed_form_rate(plant: PlantParams, ctrl: ControllerParams, step_s: float,
                     ticks: int) -> float:
    """Spin rate after ``ticks`` ZOH steps of ``step_s`` without disturbance or saturation."""
    return plant.initial_rate_radps * (1.0 - decay_rate_per_s(plant, ctrl) * step_s) ** ticks


def continuous_rate(plant: PlantParams, ctrl: ControllerParams, t_s: float) -> float:
    """omega_0 exp(-a t): the continuous-time closed form (limit of small steps)."""
    return plant.initial_rate_radps * math.exp(-decay_rate_per_s(plant, ctrl) * t_s)


def saturation_rate_radps(plant: PlantParams, ctrl: ControllerParams) -> float:
    """Largest |omega| for which the law stays unsaturated on every axis [rad/s]."""
    bx, by, bz = plant.field_body_t
    b2 = bx * bx + by * by + bz * bz
    lever = ctrl.gain * max(abs(bx), abs(by)) / b2 if b2 else 0.0
    return math.inf if lever == 0.0 else ctrl.dipole_limit_am2 / lever
