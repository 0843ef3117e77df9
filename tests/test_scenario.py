"""Scenario files: validation names the key that is wrong, and nothing starts (no ROS here)."""

from __future__ import annotations

import copy
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gnc_sim.orchestrator import ScenarioError, load_scenario
from gnc_sim.orchestrator.scenario import csv_name

REPO = Path(__file__).resolve().parent.parent

VALID = {
    'scenario': {
        'description': 'test graph',
        'nodes': {
            'sim_clock': {'package': 'gnc_sim', 'executable': 'sim_clock'},
            'plant': {'package': 'gnc_sim', 'executable': 'demo_plant'},
            'controller': {'package': 'gnc_sim', 'executable': 'demo_controller'},
        },
        'record': ['/demo/attitude_state'],
    },
    'sim_clock': {'ros__parameters': {'step_s': 0.1, 'end_s': 1.0,
                                      'participants': ['plant', 'controller', 'recorder']}},
    'plant': {'ros__parameters': {'inertia_kgm2': 0.002, 'field_body_t': [1.0e-5, 0.0, 0.0]}},
}


def write(tmp_path: Path, document, name: str = 'case.yaml') -> Path:
    path = tmp_path / name
    path.write_text(document if isinstance(document, str) else yaml.safe_dump(document))
    return path


def mutated(change) -> dict:
    document = copy.deepcopy(VALID)
    change(document)
    return document


def test_the_default_scenario_is_valid_and_resolved():
    spec = load_scenario('demo')
    assert [n.name for n in spec.nodes] == ['sim_clock', 'plant', 'controller']
    assert spec.clock.mode == 'lockstep' and spec.clock.ticks == 601
    assert 'recorder' in spec.clock.participants
    for node in spec.nodes:
        assert node.path.name == node.executable and os.access(node.path, os.X_OK)
    assert [r.csv_name for r in spec.record] == ['demo__attitude_state.csv',
                                                 'demo__dipole_command.csv']


def test_node_params_get_use_sim_time_and_the_seed(tmp_path):
    spec = load_scenario(write(tmp_path, VALID), seed=42)
    params = spec.node_params('plant')
    assert params['use_sim_time'] is True and params['seed'] == 42
    assert params['inertia_kgm2'] == 0.002
    assert spec.node_params('recorder') == {'use_sim_time': True}   # the recorder takes no seed
    assert 'seed' not in spec.node_params('sim_clock')               # nor the clock: it is not given one
    assert spec.document['scenario']['seed'] == 42
    assert 'seed' not in load_scenario(write(tmp_path, VALID)).node_params('plant')


def test_a_renamed_participant_gets_its_node_named_as_its_ack_sender(tmp_path):
    """The clock takes a participant's acks only from the node of its name; a node acknowledging
    under another name (participant_name) is written into the clock's ack_senders."""
    def rename(d):
        d['plant']['ros__parameters']['participant_name'] = 'body'
        d['sim_clock']['ros__parameters']['participants'] = ['body', 'controller', 'recorder']
    spec = load_scenario(write(tmp_path, mutated(rename)))
    assert spec.clock.ack_senders == ('body=plant',)
    assert spec.node_params('sim_clock')['ack_senders'] == ['body=plant']
    assert 'ack_senders' not in load_scenario(write(tmp_path, VALID)).node_params('sim_clock')


def test_the_wildcard_section_applies_to_every_node_that_declares_the_name(tmp_path):
    spec = load_scenario(write(tmp_path, mutated(
        lambda d: d.update({'/**': {'ros__parameters': {'fault_slowdown_s': 0.001}}}))))
    assert spec.node_params('controller')['fault_slowdown_s'] == 0.001
    assert spec.node_params('recorder')['fault_slowdown_s'] == 0.001
    assert spec.node_params('plant')['inertia_kgm2'] == 0.002
    assert 'fault_slowdown_s' not in spec.node_params('sim_clock')   # the clock does not declare it
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, mutated(
            lambda d: d.update({'/**': {'ros__parameters': {'fault_slowdown': 0.001}}}))))
    assert str(info.value) == ("/**.ros__parameters.fault_slowdown: unknown parameter 'fault_slowdown': "
                               "no node of the scenario declares it; did you mean 'fault_slowdown_s'?")


def _drop(*keys):
    def change(document):
        parent = document
        for key in keys[:-1]:
            parent = parent[key]
        del parent[keys[-1]]
    return change


def _set(value, *keys):
    def change(document):
        parent = document
        for key in keys[:-1]:
            parent = parent[key]
        parent[keys[-1]] = value
    return change


BAD = [
    (_drop('scenario'), 'scenario: missing'),
    (_drop('scenario', 'nodes'), 'scenario.nodes: missing'),
    (_drop('scenario', 'nodes', 'plant', 'executable'),
     'scenario.nodes.plant.executable: missing'),
    (_drop('scenario', 'nodes', 'plant', 'package'), 'scenario.nodes.plant.package: missing'),
    (_set(['sim_clock'], 'scenario', 'nodes'), 'scenario.nodes: must be a mapping'),
    (_set(3, 'scenario', 'nodes', 'plant', 'package'),
     'scenario.nodes.plant.package: must be a non-empty string'),
    (_set({'package': 'no_such_pkg', 'executable': 'x'}, 'scenario', 'nodes', 'plant'),
     "scenario.nodes.plant.package: unknown package 'no_such_pkg'"),
    (_set({'package': 'gnc_sim', 'executable': 'no_such_exe'}, 'scenario', 'nodes', 'plant'),
     "scenario.nodes.plant.executable: package 'gnc_sim' has no executable 'no_such_exe'"),
    (_set({'package': 'gnc_sim', 'executable': 'x', 'args': []}, 'scenario', 'nodes', 'plant'),
     'scenario.nodes.plant.args: unknown key'),
    (_set({'ros__parameters': {}}, 'plnt'), "plnt: section for an undeclared node (did you mean 'plant'?"),
    (_set({'gain': 1.0}, 'controller'), 'controller.gain: unknown key'),
    (_set({'ros__parameter': {}}, 'controller'),
     "controller.ros__parameter: unknown key (did you mean 'ros__parameters'? allowed: ros__parameters)"),
    (_set('sixty', 'sim_clock', 'ros__parameters', 'end_s'),
     'sim_clock.ros__parameters.end_s: must be a number'),
    (_set('fast!', 'sim_clock', 'ros__parameters', 'mode'),
     "sim_clock.ros__parameters.mode: unknown mode 'fast!' (one of: lockstep, paced, fast)"),
    (_drop('sim_clock', 'ros__parameters', 'end_s'), 'sim_clock.ros__parameters.end_s: is required'),
    (_set(-1.0, 'sim_clock', 'ros__parameters', 'end_s'),
     'sim_clock.ros__parameters.end_s: must be > start_s'),
    (_set(['plant', 'ctrl', 'recorder'], 'sim_clock', 'ros__parameters', 'participants'),
     "sim_clock.ros__parameters.participants: unknown node 'ctrl'"),
    (_set(['plant', 'controller'], 'sim_clock', 'ros__parameters', 'participants'),
     "sim_clock.ros__parameters.participants: must include 'recorder'"),
    (_set([1.0e-5, 0, 0], 'plant', 'ros__parameters', 'field_body_t'),
     'plant.ros__parameters.field_body_t: list mixes integers and floating-point numbers'),
    (_set(None, 'plant', 'ros__parameters', 'inertia_kgm2'),
     'plant.ros__parameters.inertia_kgm2: has no value'),
    (_set(['demo/attitude_state'], 'scenario', 'record'),
     "scenario.record[0]: must be an absolute topic name"),
    (_set('/demo/attitude_state', 'scenario', 'record'), 'scenario.record: must be a list'),
    (_set([{'topic': '/a', 'type': 'nope'}], 'scenario', 'record'), 'scenario.record[0].type'),
    (_set('no_such_module:f', 'scenario', 'figures'),
     "scenario.figures: cannot import module 'no_such_module'"),
    (_set(['x'], 'scenario', 'recrod'), "scenario.recrod: unknown key (did you mean 'record'?"),
    (_set('1', 'scenario', 'seed'), 'scenario.seed: must be an integer'),
    (_set({'package': 'gnc_sim', 'executable': 'demo_plant'}, 'scenario', 'nodes', 'recorder'),
     "scenario.nodes.recorder: 'recorder' is reserved"),
    (lambda d: (_drop('scenario', 'nodes', 'sim_clock')(d), _drop('sim_clock')(d)),
     'scenario.nodes: needs exactly one sim clock'),
    (_set(0.25, 'plant', 'ros__parameters', 'lockstep_period_s'),
     "plant.ros__parameters.lockstep_period_s: must be 0 (every tick) or a whole multiple of the "
     "clock's step_s = 0.100000000 s, got 0.250000000 s"),
    (_set(-1.0, 'plant', 'ros__parameters', 'lockstep_period_s'),
     'plant.ros__parameters.lockstep_period_s: must be >= 0'),
]


@pytest.mark.parametrize('change, expected', BAD, ids=[e for _, e in BAD])
def test_a_bad_scenario_names_the_key(tmp_path, change, expected):
    with pytest.raises(ScenarioError) as info:
        load_scenario(write(tmp_path, mutated(change)))
    assert str(info.value).startswith(expected), str(info.value)


def test_unparsable_yaml_names_the_file_and_line(tmp_path):
    path = write(tmp_path, 'scenario:\n  nodes: {a: [\n  x: 1\n')
    with pytest.raises(ScenarioError, match=r'case\.yaml: not valid YAML: line \d+, column \d+'):
        load_scenario(path)


def test_a_document_that_is_not_a_mapping(tmp_path):
    with pytest.raises(ScenarioError, match='must be a mapping of node sections'):
        load_scenario(write(tmp_path, '- just\n- a list\n'))


def test_unknown_scenario_name_lists_the_known_ones():
    with pytest.raises(ScenarioError, match=r"scenario 'nope': not found .*known scenarios: .*"):
        load_scenario('nope')


def test_a_bad_seed_is_refused(tmp_path):
    with pytest.raises(ScenarioError, match='--seed: must be an integer >= 0'):
        load_scenario(write(tmp_path, VALID), seed=-1)


def test_csv_names():
    assert csv_name('/demo/attitude_state') == 'demo__attitude_state.csv'
    assert csv_name('/clock') == 'clock.csv'


CLI_BAD = {
    'missing key': (_drop('scenario', 'nodes', 'plant', 'executable'),
                    'scenario.nodes.plant.executable: missing'),
    'wrong type': (_set('0.1', 'sim_clock', 'ros__parameters', 'step_s'),
                   'sim_clock.ros__parameters.step_s: must be a number'),
    'unknown node': (_set(['plant', 'ctrl', 'recorder'], 'sim_clock', 'ros__parameters',
                          'participants'), "participants: unknown node 'ctrl'"),
    'unknown package': (_set('gnc_simm', 'scenario', 'nodes', 'plant', 'package'),
                        "scenario.nodes.plant.package: unknown package 'gnc_simm'"),
    'unknown executable': (_set('demo_plnt', 'scenario', 'nodes', 'plant', 'executable'),
                           "package 'gnc_sim' has no executable 'demo_plnt' (it has: "),
    'unparsable YAML': ('scenario: {nodes: [\n', 'not valid YAML: line 2, column 1'),
}


@pytest.mark.parametrize('case', CLI_BAD)
def test_the_cli_refuses_a_bad_scenario_before_starting_anything(tmp_path, case):
    change, expected = CLI_BAD[case]
    path = write(tmp_path, change if isinstance(change, str) else mutated(change))
    out = tmp_path / 'run'
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', str(path),
                           '--out', str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2, proc.stderr
    assert proc.stderr.startswith('gnc run: error: ') and expected in proc.stderr, proc.stderr
    assert len(proc.stderr.splitlines()) == 1
    assert not out.exists()   # no folder, so no params, no logs: nothing was started


def test_the_cli_refuses_an_out_folder_that_is_in_use(tmp_path):
    out = tmp_path / 'run'
    out.mkdir()
    (out / 'results.json').write_text('{}')
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'run', 'demo', '--out',
                           str(out)], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'exists and is not an empty folder' in proc.stderr
    assert sorted(p.name for p in out.iterdir()) == ['results.json']


def test_set_overrides_nested_parameters_and_reads_values_as_yaml(tmp_path):
    path = write(tmp_path, VALID)
    spec = load_scenario(path, overrides=['plant.inertia_kgm2=0.004', 'plant.initial_rate_radps=6e-1',
                                          'controller.gain=2', 'sim_clock.end_s=2.0'])
    params = spec.node_params('plant')
    assert params['inertia_kgm2'] == 0.004 and params['initial_rate_radps'] == 0.6
    assert params['field_body_t'] == [1.0e-5, 0.0, 0.0]          # untouched keys stay
    assert spec.node_params('controller')['gain'] == 2
    assert spec.clock.end_s == 2.0 and spec.clock.ticks == 21
    nested = load_scenario('mission', overrides=['guidance.weights.final.H=[1000.0, 1000.0, 1000.0, 1.0, 1.0, 1.0]'])
    assert nested.node_params('guidance')['weights']['final']['H'] == [1000.0, 1000.0, 1000.0, 1.0, 1.0, 1.0]
    assert spec.document['plant']['ros__parameters']['inertia_kgm2'] == 0.004   # kept in scenario.yaml as run
    assert yaml.safe_load(path.read_text()) == VALID                            # the file is not changed


@pytest.mark.parametrize('override, expected', [
    ('plant.inertia_kgm2', 'expected NODE.PARAM=VALUE'),
    ('inertia_kgm2=3', 'expected NODE.PARAM=VALUE'),
    ('plnt.inertia_kgm2=3', "no node 'plnt' in scenario.nodes"),
    ('plant.x=[1, 2', 'value is not valid YAML'),
    ('sim_clock.step_s=fast', 'sim_clock.ros__parameters.step_s: must be a number'),
])
def test_a_bad_override_is_refused_naming_it(tmp_path, override, expected):
    with pytest.raises(ScenarioError, match=re.escape(expected)):
        load_scenario(write(tmp_path, VALID), overrides=[override])


def test_the_cli_set_option_reaches_the_nodes_parameters(tmp_path):
    path = write(tmp_path, VALID)
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'check', str(path),
                           '--set', 'sim_clock.end_s=3.0'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert '31 ticks of 0.1 s' in proc.stdout
    proc = subprocess.run([sys.executable, '-m', 'gnc_sim.orchestrator', 'check', str(path),
                           '--set', 'sim_clock.end_s=-1'], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and 'end_s' in proc.stderr


def test_a_scenario_can_extend_another_and_states_only_what_differs(tmp_path):
    base = write(tmp_path, VALID, 'base.yaml')
    variant = {'scenario': {'extends': str(base), 'description': 'a variant'},
               'plant': {'ros__parameters': {'inertia_kgm2': 0.004}}}
    spec = load_scenario(write(tmp_path, variant, 'variant.yaml'))
    assert spec.description == 'a variant' and {n.name for n in spec.nodes} == {'sim_clock', 'plant', 'controller'}
    assert spec.node('plant').params == {'inertia_kgm2': 0.004, 'field_body_t': [1.0e-5, 0.0, 0.0]}
    assert 'extends' not in spec.document['scenario'] and spec.document['scenario']['record'] == ['/demo/attitude_state']
    igrf = load_scenario('mission-igrf')                    # the shipped variant: the mission with the IGRF field
    mission = load_scenario('mission')
    assert igrf.node('attitude_plant').params == dict(mission.node('attitude_plant').params, field_model='igrf',
                                                      field_epoch_utc='2025-01-01T00:00:00')
    assert igrf.node('guidance').params == mission.node('guidance').params


def test_extending_a_missing_scenario_or_oneself_is_refused(tmp_path):
    missing = write(tmp_path, {'scenario': {'extends': 'no-such-scenario'}}, 'missing.yaml')
    with pytest.raises(ScenarioError, match="scenario 'no-such-scenario': not found"):
        load_scenario(missing)
    loop = tmp_path / 'loop.yaml'
    loop.write_text(yaml.safe_dump({'scenario': {'extends': str(loop)}}))
    with pytest.raises(ScenarioError, match='extends itself'):
        load_scenario(loop)
    with pytest.raises(ScenarioError, match='scenario.extends: must name a scenario'):
        load_scenario(write(tmp_path, {'scenario': {'extends': 3}}, 'bad.yaml'))
