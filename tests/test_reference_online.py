"""design_online (guidance.online): the least-Delta-v smooth reference up to a max transfer time, from any phase
angle and from slightly non-coplanar states, against independent two-body truth.

The paper example's two orbits (table1.example_states) with the target moved along its circular
orbit to 12 phase angles (target ahead of the servicer by 1, 30, ..., 179, ..., 330 deg), each
designed with max_transfer_time = 12,000 s (about two target orbits: enough for every phase of the
sweep above the 150 km floor; 9,000 s leaves some phases without a design). Each design is flown
through its ECI impulses with DOP853 (own right-hand side, point-mass gravity, rtol 1e-12), not with
the Kepler solver the design uses, and checked to meet the target (also integrated), to keep every
perigee above the floor and to cost no more than the fixed-time designs of design_reference (its
own starts, none of design_online's) at neighbouring transfer times.
"""

from __future__ import annotations

import ast
import math
import time
from pathlib import Path

import numpy as np
import pytest

from gnc_core.guidance import design, online, table1
from gnc_core.guidance.design import ReferenceDesignError
from gnc_core.orbit.constants import STANDARD

from _reference_truth import flight_path_angle, integrate, perigee_radius

MU = STANDARD.mu
FLOOR = 6378.137e3 + 150e3
MAX_T = 12000.0
PHASES_DEG = (1.0, 30.0, 60.0, 90.0, 120.0, 150.0, 179.0, 210.0, 240.0, 270.0, 300.0, 330.0)
A_TARGET = table1.TARGET_KM_DEG['a'] * table1.KM
N_TARGET = math.sqrt(MU / A_TARGET ** 3)
DEG = math.pi / 180.0
# Tolerances of the rendezvous against DOP853: design accepts <= 1 m and <= 1 mm/s under Kepler motion;
# DOP853 at rtol 1e-12 adds well under 1 cm over 12,000 s (the test_reference_design flights), and
# applying each Delta v as v + dv at t_i is exact. 2 m and 2 mm/s leave round-off margin and still
# catch any error of timing (1 ms of timing is ~7 m along track) or of an impulse (1 mm/s).
MISS_M = 2.0
MISS_MPS = 2e-3


def example_with_phase(phase_deg):
    """(servicer, target) ECI states with the target leading the servicer by phase_deg along its orbit.

    The target's orbit is circular, so moving it along the orbit is a rotation by the angle about its
    normal (written out here, not through gnc_core's Kepler solver). At t = 0 of the example it leads by 90 deg.
    """
    servicer, target = table1.example_states(STANDARD)
    normal = np.cross(target[:3], target[3:])
    normal /= np.linalg.norm(normal)
    angle = (phase_deg - 90.0) * DEG
    return servicer, np.concatenate([_rotate(target[:3], normal, angle), _rotate(target[3:], normal, angle)])


def _rotate(vector, axis, angle):
    return (vector * math.cos(angle) + np.cross(axis, vector) * math.sin(angle)
            + axis * np.dot(axis, vector) * (1 - math.cos(angle)))


def fly(reference, servicer_rv0):
    """DOP853 through the reference's ECI impulses from servicer_rv0: states (N, 6) before and after each."""
    before, after = [], []
    y, t0 = np.array(servicer_rv0, float), 0.0
    for t_i, dv in zip(reference.impulses.times, reference.impulses.delta_v):
        y = integrate(MU, y, (t0, t_i)).y[:, -1].copy()
        before.append(y.copy())
        y[3:] += dv
        after.append(y.copy())
        t0 = t_i
    return np.array(before), np.array(after)


_CACHE = {}


def designed(phase_deg, **options):
    key = (phase_deg, tuple(sorted(options.items())))
    if key not in _CACHE:
        servicer, target = example_with_phase(phase_deg)
        start = time.process_time()
        result = online.design_online(servicer, target, max_transfer_time=MAX_T, **options)
        _CACHE[key] = (result, time.process_time() - start)
    return _CACHE[key]


@pytest.mark.parametrize('phase_deg', PHASES_DEG)
def test_every_phase_gets_a_design_that_meets_the_target_under_point_mass_gravity(phase_deg):
    result, cpu = designed(phase_deg)
    servicer, target = example_with_phase(phase_deg)
    ref = result.reference
    assert result.phase_angle_rad == pytest.approx(phase_deg * DEG, abs=1e-9)
    assert result.out_of_plane_angle_rad < 1e-12
    assert ref.transfer_time <= MAX_T + 1e-9 and result.transfer_time_s == ref.transfer_time
    assert result.total_delta_v_mps == ref.total_delta_v
    np.testing.assert_allclose(ref.servicer_rv0, servicer, rtol=0, atol=1e-6)   # coplanar: the projection is ~identity
    before, after = fly(ref, servicer)
    target_tf = integrate(MU, target, (0.0, ref.transfer_time)).y[:, -1]
    assert np.linalg.norm(after[-1, :3] - target_tf[:3]) < MISS_M
    assert np.linalg.norm(after[-1, 3:] - target_tf[3:]) < MISS_MPS
    # every impulse along the velocity: (14)-(15) by construction (equal flight-path angles before and after)
    for b, a in zip(before, after):
        assert flight_path_angle(b[:3], a[3:]) == pytest.approx(flight_path_angle(b[:3], b[3:]), abs=1e-10)
    # every orbit flown keeps its perigee above the floor (the design keeps a 1 m margin)
    perigees = [perigee_radius(MU, s[:3], s[3:]) for s in np.vstack([servicer[None], after])]
    assert min(perigees) >= FLOOR
    assert cpu < 30.0, f'{cpu:.1f} s of CPU for one online design'


@pytest.mark.parametrize('phase_deg', PHASES_DEG)
def test_no_neighbouring_fixed_time_design_is_cheaper(phase_deg):
    """design_reference at t_f -/+ 700 s within the allowed span, from its own structured and seeded starts
    and from the chosen design itself (so that a local optimum along t_f is checked even where its own
    starts find nothing)."""
    result, _ = designed(phase_deg)
    servicer, target = example_with_phase(phase_deg)
    compared = 0
    for t_f in (result.transfer_time_s - 700.0, result.transfer_time_s + 700.0):
        if not 3300.0 <= t_f <= MAX_T:
            continue
        try:
            fixed = design.design_reference(servicer, target, transfer_time=t_f, n_seeded=2,
                                            guesses=[design.guess_from_reference(result.reference)])
        except ReferenceDesignError:
            continue
        compared += 1
        # ties: design_online takes the shortest t_f within DELTA_V_TIE_MPS of the least Delta v it found
        assert result.total_delta_v_mps <= fixed.total_delta_v + online.DELTA_V_TIE_MPS + 1e-6, t_f
    assert compared >= 1 or result.transfer_time_s > MAX_T - 700.0


def test_chosen_transfer_time_is_the_least_delta_v_of_the_scan():
    strict, _ = designed(90.0, delta_v_tie_mps=0.0)
    feasible = [p for p in strict.scan if p.total_delta_v_mps is not None]
    assert len(feasible) >= 3 and all(p.transfer_time_s <= MAX_T for p in strict.scan)
    assert all(strict.total_delta_v_mps <= p.total_delta_v_mps for p in feasible)
    failed = [p for p in strict.scan if p.total_delta_v_mps is None]
    assert all(p.reason for p in failed)
    # with the default tie, the shortest transfer time within DELTA_V_TIE_MPS of the least
    tied, _ = designed(30.0)
    feasible = [p for p in tied.scan if p.total_delta_v_mps is not None]
    least = min(p.total_delta_v_mps for p in feasible)
    assert tied.total_delta_v_mps <= least + online.DELTA_V_TIE_MPS
    assert tied.transfer_time_s == min(p.transfer_time_s for p in feasible
                                       if p.total_delta_v_mps <= least + online.DELTA_V_TIE_MPS)


def test_the_example_geometry_is_no_dearer_than_fixed_time_designs():
    result, _ = designed(90.0)
    servicer, target = table1.example_states(STANDARD)
    for t_f in (9000.0, 10500.0, MAX_T):
        fixed = design.design_reference(servicer, target, transfer_time=t_f, guesses=[design.table1_guess()])
        assert result.total_delta_v_mps <= fixed.total_delta_v + online.DELTA_V_TIE_MPS, t_f


def test_too_short_a_max_transfer_time_is_refused_naming_the_phase():
    # 90 deg to make up: no design under about 8,700 s above the floor (errata); 7,000 s has none
    servicer, target = example_with_phase(90.0)
    with pytest.raises(ReferenceDesignError, match=r'leads the servicer by 90\.0 deg') as info:
        online.design_online(servicer, target, max_transfer_time=7000.0)
    message = str(info.value)
    assert 't_f <= 7000 s' in message and 'longer max_transfer_time' in message
    assert 'least miss reached' in message or 'no start kept' in message


def test_same_inputs_give_the_same_design():
    servicer, target = example_with_phase(210.0)
    first = online.design_online(servicer, target, max_transfer_time=MAX_T)
    second = online.design_online(servicer, target, max_transfer_time=MAX_T)
    assert np.array_equal(first.reference.impulse_times, second.reference.impulse_times)
    assert np.array_equal(first.reference.delta_v_tangential, second.reference.delta_v_tangential)
    assert np.array_equal(first.reference.impulses.delta_v, second.reference.impulses.delta_v)
    assert first.scan == second.scan
    assert first.summary() == second.summary()


def _raan_tilted(servicer, delta_raan):
    """The servicer's state rotated about the ECI z axis: its RAAN moves by delta_raan, nothing else."""
    z = np.array([0.0, 0.0, 1.0])
    return np.concatenate([_rotate(servicer[:3], z, delta_raan), _rotate(servicer[3:], z, delta_raan)])


def _plane_angle_of_raan_change(inclination, delta_raan):
    """Spherical trigonometry: angle between two orbit normals of equal inclination, RAANs delta_raan apart."""
    return math.acos(math.cos(inclination) ** 2 + math.sin(inclination) ** 2 * math.cos(delta_raan))


def _raan_change_for_angle(inclination, angle):
    return math.acos((math.cos(angle) - math.cos(inclination) ** 2) / math.sin(inclination) ** 2)


@pytest.mark.parametrize('tilt_deg', (0.005, 0.02, 0.1))
def test_slightly_non_coplanar_states_are_designed_in_the_target_plane(tilt_deg):
    inclination = table1.INCLINATION_DEG * DEG
    delta_raan = _raan_change_for_angle(inclination, tilt_deg * DEG)     # 0.057, 0.23, 1.15 deg of RAAN
    servicer, target = table1.example_states(STANDARD)
    tilted = _raan_tilted(servicer, delta_raan)
    result = online.design_online(tilted, target, max_transfer_time=MAX_T)
    assert result.out_of_plane_angle_rad == pytest.approx(_plane_angle_of_raan_change(inclination, delta_raan),
                                                          rel=1e-6)
    assert result.out_of_plane_angle_rad == pytest.approx(tilt_deg * DEG, rel=1e-6)
    projected = result.reference.servicer_rv0
    # the projection: in the target's plane, same radius, speed and r.v (flight-path angle)
    h_target = np.cross(target[:3], target[3:])
    h_projected = np.cross(projected[:3], projected[3:])
    assert np.linalg.norm(np.cross(h_projected, h_target)) / (np.linalg.norm(h_projected)
                                                              * np.linalg.norm(h_target)) < 1e-12
    assert np.linalg.norm(projected[:3]) == pytest.approx(np.linalg.norm(tilted[:3]), rel=1e-14)
    assert np.linalg.norm(projected[3:]) == pytest.approx(np.linalg.norm(tilted[3:]), rel=1e-14)
    assert np.dot(projected[:3], projected[3:]) == pytest.approx(np.dot(tilted[:3], tilted[3:]), rel=1e-9, abs=1e-3)
    # the residual the NMPC must fly out: the servicer's distance and speed normal to the target's plane
    n_target = h_target / np.linalg.norm(h_target)
    assert result.out_of_plane_position_m == pytest.approx(abs(np.dot(tilted[:3], n_target)), rel=1e-9, abs=1e-6)
    assert result.out_of_plane_velocity_mps == pytest.approx(abs(np.dot(tilted[3:], n_target)), rel=1e-9, abs=1e-9)
    assert result.projection_residual_position_m <= np.linalg.norm(tilted[:3]) * tilt_deg * DEG * (1 + 1e-9)
    assert result.projection_residual_position_m >= result.out_of_plane_position_m * (1 - 1e-9)
    # its in-plane trajectory meets the target under point-mass gravity
    _, after = fly(result.reference, projected)
    target_tf = integrate(MU, target, (0.0, result.transfer_time_s)).y[:, -1]
    assert np.linalg.norm(after[-1, :3] - target_tf[:3]) < MISS_M
    assert np.linalg.norm(after[-1, 3:] - target_tf[3:]) < MISS_MPS
    assert min(perigee_radius(MU, s[:3], s[3:]) for s in np.vstack([projected[None], after])) >= FLOOR


def test_planes_beyond_the_tolerance_are_refused_naming_the_angle():
    inclination = table1.INCLINATION_DEG * DEG
    servicer, target = table1.example_states(STANDARD)
    tilted = _raan_tilted(servicer, _raan_change_for_angle(inclination, 1.0 * DEG))
    with pytest.raises(ReferenceDesignError, match=r'1 deg .* beyond the coplanar tolerance of 0\.573 deg'):
        online.design_online(tilted, target, max_transfer_time=MAX_T)
    with pytest.raises(ReferenceDesignError, match='0.02 deg'):
        online.design_online(_raan_tilted(servicer, _raan_change_for_angle(inclination, 0.02 * DEG)), target,
                             max_transfer_time=MAX_T, coplanar_tolerance_rad=0.01 * DEG)


def test_bad_input_is_refused():
    servicer, target = table1.example_states(STANDARD)
    with pytest.raises(ValueError, match='target_rv'):
        online.design_online(servicer, target[:5], max_transfer_time=MAX_T)
    with pytest.raises(ValueError, match='max_transfer_time'):
        online.design_online(servicer, target, max_transfer_time=float('nan'))
    with pytest.raises(ValueError, match='transfer_time must exceed'):
        online.design_online(servicer, target, max_transfer_time=200.0)


def test_summary_is_plain_numbers():
    import json
    result, _ = designed(90.0)
    summary = json.loads(json.dumps(result.summary()))
    assert summary['transfer_time_s'] == result.transfer_time_s
    assert summary['reference']['total_delta_v_mps'] == result.total_delta_v_mps
    assert len(summary['scan']) == len(result.scan)


def test_the_guidance_import_graph_is_acyclic():
    """Every import between gnc_core.guidance modules, function-level ones included: no cycle."""
    folder = Path(online.__file__).resolve().parent
    modules = {path.stem for path in folder.glob('*.py')}
    graph = {}
    for name in modules:
        tree = ast.parse((folder / f'{name}.py').read_text())
        edges = set()
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level == 1:
                if node.module:
                    edges.add(node.module.split('.')[0])
                else:
                    edges.update(alias.name for alias in node.names)
            elif isinstance(node, ast.ImportFrom) and (node.module or '').startswith('gnc_core.guidance.'):
                edges.add(node.module.split('.')[2])
        graph[name] = edges & modules
    assert 'reference' not in graph['design'] and 'design' not in graph['trajectory']
    state = {}

    def visit(name, path):
        state[name] = 'open'
        for child in sorted(graph[name]):
            assert state.get(child) != 'open', f'import cycle: {" -> ".join(path + [child])}'
            if child not in state:
                visit(child, path + [child])
        state[name] = 'done'

    for name in sorted(graph):
        if name not in state:
            visit(name, [name])
