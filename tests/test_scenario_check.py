"""`check` is the nodes' own start-up validation, run offline; no typo passes silently; YAML 1.2 numbers.

The table of bad scenarios is refused by `check` and by `run` with the same one-line message, and
`run` refuses before it creates its folder (so nothing started). The nodes themselves, started as
`ros2 run` starts them, refuse a parameter they do not declare (rclpy alone would ignore it) and
give the clock's message for a bad step; the names `check` finds each node declares are the ones
the real node declares.
"""

from __future__ import annotations

import copy
import math
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from gnc_sim.clock import core as clock_core
from gnc_sim.offline_params import RCLPY_PARAMETERS
from gnc_sim.orchestrator import ScenarioError, load_scenario
from gnc_sim.orchestrator.cli import main as cli_main
from gnc_sim.orchestrator.scenario import dump_yaml, load_yaml, node_class

from _processes import NodeProcesses, executable
from test_scenario import VALID

REPO = Path(__file__).resolve().parent.parent
SCENARIOS = sorted((REPO / 'scenarios').glob('*.yaml'))

DEMO = VALID       # the demo graph, one second long


def _with(section: str, **params):
    def change(document):
        document.setdefault(section, {}).setdefault('ros__parameters', {}).update(params)
    return change


# (file change or None, --set overrides, the message both check and run give)
BAD = {
    'typo in a node parameter': (
        _with('plant', initial_rate_radp=0.1), [],
        "plant.ros__parameters.initial_rate_radp: unknown parameter 'initial_rate_radp' of node 'plant' "
        "(demo_plant); did you mean 'initial_rate_radps'?"),
    'typo in the clock section': (
        _with('sim_clock', ack_timout_s=5.0), [],
        "sim_clock.ros__parameters.ack_timout_s: unknown parameter 'ack_timout_s' of node 'sim_clock' "
        "(sim_clock); did you mean 'ack_timeout_s'?"),
    'typo in --set': (
        None, ['plant.inertia_kgm=0.1'],
        "--set 'plant.inertia_kgm=0.1': unknown parameter 'inertia_kgm' of node 'plant' (demo_plant); "
        "did you mean 'inertia_kgm2'?"),
    'typo in the recorder section': (
        _with('recorder', fault_slowdown=0.1), [],
        "recorder.ros__parameters.fault_slowdown: unknown parameter 'fault_slowdown' of node 'recorder' "
        "(the orchestrator's recorder); did you mean 'fault_slowdown_s'?"),
    'typo in a scenario key': (
        lambda d: d['scenario'].update(summry=['x']), [],
        "scenario.summry: unknown key (did you mean 'summary'? allowed: "),
    'a misspelt bag mode': (
        lambda d: d['scenario'].update(bag='recordd'), [],
        "scenario.bag: must be one of all, recorded, none (all: every topic of the graph; recorded: the "
        "topics of scenario.record; none: no bag), got 'recordd'; did you mean 'recorded'?"),
    'a misspelt record key': (
        lambda d: d['scenario'].update(record=[{'topic': '/demo/attitude_state', 'wal': True}]), [],
        "scenario.record[0].wal: unknown key (did you mean 'wall'? allowed: topic, type, wall)"),
    'a misspelt node section': (
        lambda d: d.update(plnt={'ros__parameters': {'inertia_kgm2': 0.002}}), [],
        "plnt: section for an undeclared node (did you mean 'plant'? declared in scenario.nodes: "),
    'a misspelt name in /**': (
        _with('/**', fault_slowdown=0.1), [],
        "/**.ros__parameters.fault_slowdown: unknown parameter 'fault_slowdown': no node of the scenario "
        "declares it; did you mean 'fault_slowdown_s'?"),
    'a step the clock refuses': (
        _with('sim_clock', step_s=0.7), [],
        "sim_clock.ros__parameters.end_s: end_s - start_s = 1.000000000 s is not a whole number of steps "
        "of step_s = 0.700000000 s (e.g. end_s = 0.700000000 or 1.400000000)"),
    'a node value out of range': (
        _with('plant', inertia_kgm2=-1.0), [],
        'plant.ros__parameters.inertia_kgm2: must be > 0.0, got -1.0'),
    'a value out of range by --set': (
        None, ['controller.dipole_limit_am2=0'],
        'controller.ros__parameters.dipole_limit_am2: must be > 0.0, got 0.0'),
    'a bad period combination': (
        _with('controller', lockstep_period_s=0.25), [],
        "controller.ros__parameters.lockstep_period_s: must be 0 (every tick) or a whole multiple of the "
        "clock's step_s = 0.100000000 s, got 0.250000000 s"),
}


def _scenario_file(tmp_path: Path, change) -> Path:
    document = copy.deepcopy(DEMO)
    if change is not None:
        change(document)
    path = tmp_path / 'case.yaml'
    path.write_text(yaml.safe_dump(document))
    return path


def _cli(args: list[str], capsys) -> tuple[int, str]:
    code = cli_main(args)
    return code, capsys.readouterr().err


@pytest.mark.parametrize('case', BAD)
def test_check_and_run_refuse_the_same_way_before_starting_anything(tmp_path, capsys, case):
    change, overrides, expected = BAD[case]
    path = _scenario_file(tmp_path, change)
    sets = [arg for text in overrides for arg in ('--set', text)]
    code, err = _cli(['check', str(path)] + sets, capsys)
    assert code == 2 and err.startswith('gnc check: error: '), err
    message = err[len('gnc check: error: '):].rstrip('\n')
    assert '\n' not in message and message.startswith(expected), message
    out = tmp_path / 'run'
    code, err = _cli(['run', str(path), '--out', str(out), '--no-progress'] + sets, capsys)
    assert code == 2 and err == f'gnc run: error: {message}\n', err
    assert not out.exists()        # no run folder: no params file was written, no node started


def test_the_step_message_is_the_clocks_own():
    """`check` says what the clock says at start-up (its core's ConfigError, word for word)."""
    with pytest.raises(clock_core.ConfigError) as clock:
        clock_core.config_from_parameters({'step_s': 0.7, 'end_s': 1.0, 'participants': ['a']})
    with pytest.raises(ScenarioError) as check:
        load_scenario_from(DEMO, _with('sim_clock', step_s=0.7))
    assert str(clock.value) == "parameter 'end_s': " + str(check.value).split(': ', 1)[1]


def load_scenario_from(document, change, **kwargs):
    import tempfile
    with tempfile.TemporaryDirectory() as folder:
        return load_scenario(_scenario_file(Path(folder), change), **kwargs)


def test_a_guidance_parameter_of_the_mission_is_checked_before_the_run():
    """The guidance's own start-up check (a hold period no longer than its burn) refuses it in check."""
    with pytest.raises(ScenarioError) as info:
        load_scenario('mission', overrides=['guidance.hold.period_s=1.0'])
    assert str(info.value).startswith('guidance.ros__parameters.hold.period_s: must be 0 (no hold) or '
                                      'longer than the burn'), str(info.value)
    with pytest.raises(ScenarioError) as info:        # the attitude plant's periods, checked together
        load_scenario('mission', overrides=['attitude_plant.lockstep_period_s=0.4'])
    assert str(info.value) == ("attitude_plant.ros__parameters.orbit_state_period_s: must be a whole multiple of "
                               "this plant's lockstep_period_s (0.400000000 s), got 1.000000000 s")
    with pytest.raises(ScenarioError, match=r"unknown parameter 'initial_rate_radp' of node 'attitude_plant' "
                                            r"\(attitude_plant\); did you mean 'initial_rate_radps'\?"):
        load_scenario('mission', overrides=['attitude_plant.initial_rate_radp=[0.1, 0.1, 0.1]'])


def test_the_mission_attitude_loop_and_a_replay_schedule_are_checked_before_the_run():
    """The slower loop after the detumble must be a multiple of the control period (both nodes'
    config); a live node's parameter_schedule (the replay of a run's live changes) is a known name."""
    with pytest.raises(ScenarioError, match=r'control_period_after_detumble_s: must be a whole multiple of '
                                            r'control_period_s \(0.2 s\), got 0.3'):
        load_scenario('mission', overrides=['detumble_ctrl.control_period_after_detumble_s=0.3'])
    spec = load_scenario('mission', overrides=["detumble_ctrl.parameter_schedule=['10.0 gain_scale 2.0']",
                                               "mission_manager.parameter_schedule=['5.0 dwell_s 100.0']"])
    assert spec.node_params('detumble_ctrl')['parameter_schedule'] == ['10.0 gain_scale 2.0']
    with pytest.raises(ScenarioError, match="did you mean 'parameter_schedule'"):
        load_scenario('mission', overrides=["guidance.parameter_schedul=['5.0 polish true']"])


def test_an_onboard_model_unlike_the_plants_truth_is_a_warning_not_an_error(capsys):
    """Guidance's propulsion.* (its onboard model of the servicer) against the orbit plant's servicer.*:
    the shipped scenarios give both one YAML anchor, so they agree. A different one is a legitimate
    study (a guidance that believes a stronger spacecraft than it flies), so check passes it, naming
    the nodes and each field that differs; the run lists the same in results.json (the graph test)."""
    for name in ('mission', 'mission-igrf', 'rendezvous', 'rendezvous-best'):
        assert load_scenario(name).warnings == (), name
    spec = load_scenario('rendezvous', overrides=['guidance.propulsion.thrust_n=2e4'])
    assert spec.warnings == ("guidance's onboard model propulsion/servicer differs from orbit_plant's: thrust_n "
                             '20000.0 against 10000.0 (a deliberate study? else give both one YAML anchor)',)
    spec = load_scenario('mission', overrides=['orbit_plant.servicer.propellant_kg=100.0',
                                               'orbit_plant.servicer.isp_s=220.0'])
    assert len(spec.warnings) == 1 and 'isp_s 300.0 against 220.0, propellant_kg 220.0 against 100.0' in spec.warnings[0]
    assert cli_main(['check', 'rendezvous', '--set', 'guidance.propulsion.mass_kg=400.0']) == 0
    captured = capsys.readouterr()
    assert 'is valid' in captured.out
    assert "warning: guidance's onboard model propulsion/servicer differs from orbit_plant's: mass_kg 400.0 " \
           'against 354.0' in captured.err
    with pytest.raises(ScenarioError, match=r'guidance.ros__parameters.propulsion.propellant_kg: must be below '
                                            r'propulsion.mass_kg = 200.0 kg'):
        load_scenario('rendezvous', overrides=['guidance.propulsion.mass_kg=200.0'])


@pytest.mark.parametrize('path', SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_every_shipped_scenario_passes_check_with_every_node_checked(path, capsys):
    spec = load_scenario(path)
    assert all(node.declared for node in spec.nodes), [n.name for n in spec.nodes if not n.declared]
    for node in spec.nodes:          # a node's params file holds only names it declares
        assert set(_flat(spec.node_params(node.name))) <= node.declared
    assert cli_main(['check', str(path)]) == 0
    assert 'is valid' in capsys.readouterr().out


def _flat(params: dict, prefix: str = '') -> list[str]:
    names = []
    for key, value in params.items():
        names += _flat(value, f'{prefix}{key}.') if isinstance(value, dict) else [f'{prefix}{key}']
    return names


# -- YAML 1.2 numbers ------------------------------------------------------------------------------

@pytest.mark.parametrize('text, value', [
    ('6e2', 600.0), ('1e-3', 0.001), ('1.0e5', 100000.0), ('7.8379e+15', 7.8379e15), ('-2E3', -2000.0),
    ('.5', 0.5), ('5.', 5.0), ('+5', 5), ('-5', -5), ('0', 0), ('0755', 755), ('0o17', 15), ('0x1F', 31),
    ('.inf', math.inf), ('-.inf', -math.inf), ('+.INF', math.inf),
])
def test_numbers_are_yaml_1_2_numbers(text, value):
    parsed = load_yaml(text)
    assert parsed == value and type(parsed) is type(value), (text, parsed)


def test_nan_is_a_float_and_words_stay_strings():
    assert math.isnan(load_yaml('.nan')) and math.isnan(load_yaml('.NaN'))
    for text in ('eci', 'body', 'inf', 'nan', 'e5', '1e', '1.2.3', '1_000', '0x', '0b101', '6e2s', 'rtn',
                 '2025-01-01T00:00:00'):
        assert load_yaml(text) == text, text
    assert load_yaml('true') is True and load_yaml('false') is False and load_yaml('null') is None
    assert load_yaml('[6e2, eci, 1e-3]') == [600.0, 'eci', 0.001]
    assert load_yaml("'6e2'") == '6e2'                     # quoted: a string
    for value in ('6e2', '1e-3', '0755', 'eci', 600.0, 1e-5, 7, [0.0, 1e-5]):
        assert load_yaml(dump_yaml(value)) == value        # written so that it reads back the same


def test_scenario_files_and_set_read_numbers_as_yaml_1_2(tmp_path):
    path = tmp_path / 'case.yaml'
    text = yaml.safe_dump(DEMO).replace('end_s: 1.0', 'end_s: 6e1')
    path.write_text(text.replace('inertia_kgm2: 0.002', 'inertia_kgm2: 2e-3'))
    spec = load_scenario(path, overrides=['plant.initial_rate_radps=6e2'])
    assert spec.clock.end_s == 60.0 and spec.clock.ticks == 601
    assert spec.node_params('plant')['inertia_kgm2'] == 0.002
    assert spec.node_params('plant')['initial_rate_radps'] == 600.0
    with pytest.raises(ScenarioError, match=r'plant\.ros__parameters\.initial_rate_radps: must be finite, got inf'):
        load_scenario(path, overrides=['plant.initial_rate_radps=.inf'])
    with pytest.raises(ScenarioError, match=r"plant\.ros__parameters\.initial_rate_radps: must be a number, "
                                            r"got str 'fast'"):
        load_scenario(path, overrides=['plant.initial_rate_radps=fast'])
    orbit = load_scenario('orbit-coast', overrides=['orbit_plant.integration_step_s=5e0'])
    assert orbit.node_params('orbit_plant')['integration_step_s'] == 5.0
    assert orbit.node_params('orbit_plant')['spacecraft'] == ['servicer', 'target']   # names stay strings


# -- the nodes themselves (real processes) ---------------------------------------------------------

def _start(procs: NodeProcesses, name: str, args: list[str]) -> tuple[int, str]:
    proc = procs.spawn(name, args)
    code = proc.wait(timeout=60)
    return code, procs.log(name)


def test_a_node_refuses_a_parameter_it_does_not_declare(tmp_path, ros_env):
    plant = executable('gnc_sim', 'demo_plant')
    params = tmp_path / 'plant.yaml'
    params.write_text(yaml.safe_dump({'plant': {'ros__parameters': {'inertia_kgm2': 0.002, 'intertia_kgm2': 0.1}}}))
    with NodeProcesses(tmp_path, ros_env) as procs:
        code, log = _start(procs, 'by_p', [plant, '--ros-args', '-r', '__node:=plant',
                                           '-p', 'initial_rate_radp:=0.1'])
        assert code == 2, log
        assert log.strip().splitlines()[-1] == ("plant: error: unknown parameter 'initial_rate_radp' of node "
                                                "'plant' (demo_plant); did you mean 'initial_rate_radps'?")
        code, log = _start(procs, 'by_file', [plant, '--ros-args', '-r', '__node:=plant',
                                              '--params-file', str(params)])
        assert code == 2, log
        assert log.strip().splitlines()[-1] == ("plant: error: unknown parameter 'intertia_kgm2' of node "
                                                "'plant' (demo_plant); did you mean 'inertia_kgm2'?")


def test_the_clock_process_refuses_the_step_check_refuses_with_the_same_words(tmp_path, ros_env):
    with pytest.raises(ScenarioError) as check:
        load_scenario_from(DEMO, _with('sim_clock', step_s=0.7))
    key, problem = str(check.value).split(': ', 1)
    with NodeProcesses(tmp_path, ros_env) as procs:
        code, log = _start(procs, 'clock', [executable('gnc_sim', 'sim_clock'), '--ros-args',
                                            '-p', 'step_s:=0.7', '-p', 'end_s:=1.0',
                                            '-p', 'participants:=[plant]'])
    assert code == 2, log
    assert key == 'sim_clock.ros__parameters.end_s'
    assert log.strip().splitlines()[-1] == f"sim_clock: error: parameter 'end_s': {problem}"


@pytest.mark.parametrize('scenario', ['demo', 'mission', 'detumble-b-sensors'])
def test_check_knows_the_names_each_real_node_declares(tmp_path, ros_domain, scenario):
    """Each node built for real (in this process, with its params file) declares exactly the names
    the offline check computed for it: what check passes, the node takes, and the reverse."""
    import rclpy
    from rclpy.context import Context
    from gnc_sim.orchestrator import rundir
    spec = load_scenario(scenario, seed=3)
    files = rundir.create(spec, tmp_path / 'run')
    context = Context()
    rclpy.init(context=context, domain_id=ros_domain.domain_id)
    try:
        for node_spec in spec.nodes:
            cls = node_class(node_spec.package, node_spec.executable)
            node = cls(cli_args=['--ros-args', '-r', f'__node:={node_spec.name}', '--params-file',
                                 str(files[node_spec.name])], context=context)
            try:
                real = set(node._parameters) - RCLPY_PARAMETERS
                assert real == set(node_spec.declared) - RCLPY_PARAMETERS, (node_spec.name, real ^ node_spec.declared)
                assert set(node._parameter_overrides) <= set(node._parameters)
            finally:
                node.destroy_node()
    finally:
        context.try_shutdown()


def test_the_run_folder_files_read_back_the_same_with_yaml_1_1_and_1_2():
    """Params files are read by ROS, by figures and by PyYAML alone: what could be no string in
    either YAML version is quoted."""
    for value in ('6e2', '1_000', '2025-01-01T00:00:00', '0755', 'yes', 'eci'):
        text = dump_yaml({'x': value})
        assert load_yaml(text) == {'x': value} and yaml.safe_load(text) == {'x': value}, text
    for value in (600.0, 1e-5, 7.8379e15, 755, -3, True):
        text = dump_yaml({'x': value})
        assert load_yaml(text) == {'x': value} and yaml.safe_load(text) == {'x': value}, text
