"""Every figures function survives a bad trajectory (issue 10, item 3): empty, one-row, escaping,
impacting and NaN records give a strict-JSON dict with what could not be computed named in
``missing``, never an exception. ROS-free: the rows and the params files are generated here."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from gnc_core.guidance.table1 import example_states
from gnc_sim.orchestrator.results import json_safe
from gnc_sim.recorded import attempt, guarded, missing

REPO = Path(__file__).resolve().parent.parent
NS = 1_000_000_000
SERVICER, TARGET = example_states()


def stamp(t_s: float, field: str = 'header.stamp') -> dict:
    t_ns = round(t_s * NS)
    return {f'{field}.sec': t_ns // NS, f'{field}.nanosec': t_ns % NS}


def orbit_rows(name: str, times, states) -> list[dict]:
    rows = []
    for t, rv in zip(times, states):
        row = dict(stamp(t), **{'header.frame_id': 'eci', 'spacecraft': name, 'mass_kg': 0.0})
        row.update({f'position_eci_m.{c}': float(v) for c, v in zip('xyz', rv[:3])})
        row.update({f'velocity_eci_mps.{c}': float(v) for c, v in zip('xyz', rv[3:])})
        rows.append(row)
    return rows


def straight(rv0, velocity, times):
    """States along a straight line from rv0's position at constant ``velocity`` (3,) [m/s]."""
    r = np.asarray(rv0[:3]) + np.outer(times, velocity)
    return np.hstack([r, np.tile(velocity, (len(times), 1))])


TIMES = np.arange(0.0, 3001.0, 10.0)
RADIAL = np.asarray(SERVICER[:3]) / np.linalg.norm(SERVICER[:3])
TRAJECTORIES = {    # servicer states of each kind of bad run (the target coasts on its orbit, as recorded)
    'escaping': (TIMES, straight(SERVICER, 20e3 * RADIAL, TIMES)),              # 20 km/s outwards
    'impacting': (TIMES, straight(SERVICER, -2.5e3 * RADIAL, TIMES)),           # through the centre and out
    'nan': (TIMES[:5], np.vstack([np.tile(SERVICER, (4, 1)), np.full((1, 6), math.nan)])),
    'one state': (TIMES[:1], np.asarray([SERVICER])),
}


def target_rows(times):
    from orbit_plant import core
    return orbit_rows('target', times, core.coast_reference(TARGET, times) if len(times) > 1 else [TARGET])


def orbit_records(kind: str) -> dict:
    """The servicer's and the target's recorded states of a bad run of ``kind`` ({} for 'empty')."""
    if kind == 'empty':
        return {}
    times, states = TRAJECTORIES[kind]
    return {'/servicer/orbit_state': orbit_rows('servicer', times, states), '/target/orbit_state': target_rows(times)}


def write_params(run_dir: Path, scenario: str, nodes) -> dict:
    document = yaml.safe_load((REPO / 'scenarios' / f'{scenario}.yaml').read_text())
    (run_dir / 'params').mkdir(parents=True, exist_ok=True)
    (run_dir / 'scenario.yaml').write_text(yaml.safe_dump(document))
    for node in nodes:
        section = {node: document.get(node) or {'ros__parameters': {}}}
        (run_dir / 'params' / f'{node}.yaml').write_text(yaml.safe_dump(section))
    return document


def strict_json(figures) -> dict:
    assert isinstance(figures, dict)
    return json.loads(json.dumps(json_safe(figures), allow_nan=False))


def command_rows(burns) -> list[dict]:
    rows = []
    for start, dv in burns:
        row = dict(stamp(start - 1.0), **stamp(start, 'burn_start'))
        row.update({'header.frame_id': 'eci', 'spacecraft': 'servicer', 'burn_duration_s': 30.0})
        row.update({f'delta_v_eci_mps.{c}': float(v) for c, v in zip('xyz', dv)})
        rows.append(row)
    return rows


def status_rows(kinds) -> list[dict]:
    return [dict(stamp(t), **{'header.frame_id': 'eci', 'horizon': h, 'cost': 1.0, 'predicted_miss_m': 10.0,
                              'kind': kind, 'generations': 3, 'process_model': 'first_order', 'fallback': False,
                              'message': ''}) for t, h, kind in kinds]


# --- the helpers ---------------------------------------------------------------------------------------

def test_guarded_keeps_what_was_computed_and_names_the_error(capsys):
    def body(run_dir, records, figures):
        figures['first'] = 1.0
        attempt(figures, 'second', lambda: 1.0 / 0.0, names=('second_value',))
        figures['third'] = len(records['/x'])          # KeyError: the body stops here
        figures['never'] = True

    figures = guarded(body)('/nonexistent', {})
    assert figures['first'] == 1.0 and figures['second_value'] is None and 'never' not in figures
    assert figures['missing']['second'] == 'could not be computed: ZeroDivisionError: float division by zero'
    assert figures['missing']['figures'] == "stopped before the end: KeyError: '/x'"
    assert 'Traceback' in capsys.readouterr().err
    report = {}
    missing(report, 'arrival', 'no velocity-matching impulse', names=('final_distance_m',))
    assert report == {'missing': {'arrival': 'no velocity-matching impulse'}, 'final_distance_m': None}


# --- each figures function -----------------------------------------------------------------------------

@pytest.mark.parametrize('kind', ['empty'] + list(TRAJECTORIES))
def test_orbit_plant_figures(tmp_path, kind):
    from orbit_plant.figures import compute
    write_params(tmp_path, 'orbit-coast', ['orbit_plant'])
    records = orbit_records(kind)
    figures = strict_json(compute(tmp_path, records))
    if kind == 'empty':
        assert figures['missing'] == {'orbit states': 'no /<name>/orbit_state rows were recorded'}
        return
    assert figures['target']['states'] == len(TRAJECTORIES[kind][0])
    if kind == 'escaping':
        assert figures['servicer']['final_specific_energy_jpkg'] > 0 and 'missing' not in figures
    if kind == 'impacting':        # through the centre: no DOP853 coast from it, the rest is there
        assert figures['servicer']['min_altitude_m'] < -6000e3
        assert figures['servicer']['max_position_error_m'] is None
        assert 'DOP853 propagation failed' in figures['missing']['servicer vs DOP853']
    if kind == 'nan':
        assert figures['servicer']['states'] == 4
        assert figures['missing'] == {'servicer states': '1 of 5 states are not finite (the first at t = 40.000 s): '
                                                         'left out'}


@pytest.fixture(scope='module')
def rendezvous_reference(tmp_path_factory):
    """The rendezvous-best reference, designed once from its params (the same for every case; ~8 s)."""
    from nmpc_guidance.figures import reference_from_params
    run_dir = tmp_path_factory.mktemp('reference')
    write_params(run_dir, 'rendezvous-best', ['guidance'])
    return reference_from_params(run_dir)


@pytest.mark.parametrize('kind', ['empty'] + list(TRAJECTORIES))
def test_rendezvous_figures(tmp_path, kind, rendezvous_reference, monkeypatch):
    """Statuses and commands say the rendezvous completed (all 5 impulses), so every figure is tried
    on the bad trajectory."""
    from nmpc_guidance import figures as module
    from nmpc_guidance.figures import compute
    monkeypatch.setattr(module, 'reference_from_params', lambda run_dir: rendezvous_reference)
    write_params(tmp_path, 'rendezvous-best', ['guidance'])
    records = orbit_records(kind)
    if kind != 'empty':
        last = float(TRAJECTORIES[kind][0][-1])
        burns = [(t, (10.0, -5.0, 1.0)) for t in np.linspace(0.0, max(last - 40.0, 0.0), 5) + 10.0]
        records.update({'/servicer/impulse_command': command_rows(burns),
                        '/guidance/status': status_rows([(b[0] - 1.0, k + 1, 'final' if k == 3 else 'tracking')
                                                         for k, b in enumerate(burns)])})
    figures = strict_json(compute(tmp_path, records))
    assert figures['reference_delta_v_mps'] > 0          # the reference is rebuilt from the params alone
    if kind == 'empty':
        assert figures['completed'] is False and figures['missing']['arrival']
        return
    assert figures['completed'] is True and len(figures['horizons']) == 5
    if kind in ('escaping', 'impacting'):
        assert figures['final_distance_m'] > 1e5


@pytest.mark.parametrize('kind', ['empty'] + list(TRAJECTORIES))
def test_mission_figures(tmp_path, kind):
    from gnc_mission.figures import compute
    write_params(tmp_path, 'mission', ['guidance'])
    records = orbit_records(kind)
    if kind != 'empty':
        records.update({'/servicer/applied_burn': command_rows([(20.0, (1e6, 0.0, 0.0))]),
                        '/guidance/status': status_rows([(float(TRAJECTORIES[kind][0][-1]), 5, 'match')])})
    figures = strict_json(compute(tmp_path, records))
    assert figures['missing']['design'] and figures['completed'] is False
    if kind == 'empty':
        assert figures['missing']['detumble'] and figures['orbit_period_s'] is None


@pytest.mark.parametrize('kind', ['empty', 'one state', 'nan'])
def test_detumble_figures(tmp_path, kind):
    from detumble_ctrl.figures import compute
    write_params(tmp_path, 'detumble-b', ['attitude_plant', 'detumble_ctrl'])
    rows = []
    rates = {'empty': [], 'one state': [(0.6, -0.7, -0.4)], 'nan': [(0.6, -0.7, -0.4), (math.nan, 0.0, 0.0)]}[kind]
    for k, w in enumerate(rates):
        row = dict(stamp(0.2 * k), **{'header.frame_id': 'body'})
        row.update({f'angular_velocity_body_radps.{c}': v for c, v in zip('xyz', w)})
        row.update({f'magnetic_field_body_t.{c}': v for c, v in zip('xyz', (2e-5, 0.0, -4e-5))})
        row.update({f'q_orbit_to_body.{c}': v for c, v in zip('xyzw', (0.0, 0.0, 0.0, 1.0))})
        rows.append(row)
    figures = strict_json(compute(tmp_path, {'/attitude/state': rows} if rows else {}))
    assert figures['missing'], figures


@pytest.mark.parametrize('kind', ['empty', 'one state'])
def test_demo_figures(tmp_path, kind):
    from gnc_sim.demo.figures import compute
    write_params(tmp_path, 'demo', ['plant', 'controller'])
    rows = [] if kind == 'empty' else [dict(stamp(0.0), **{'header.frame_id': 'body',
                                                            'angular_velocity_body_radps.x': 0.3,
                                                            'angular_velocity_body_radps.y': 0.0,
                                                            'angular_velocity_body_radps.z': 0.0})]
    figures = strict_json(compute(tmp_path, {'/demo/attitude_state': rows}))
    assert figures['missing'], figures
