"""``ros2 service | param | topic pub | interface`` of the workspace's subset, against live nodes.

One graph per module, in a leased ROS domain: the sim clock started paused (its /clock/pause,
/clock/resume and /clock/step services; the participant 'x' never acks, so the clock never
gets past its first tick, and its ack timeouts are long enough not to end it meanwhile) and the
demo plant with two parameters overridden (so values read back are the node's, not defaults).
Pure parts (YAML to fields, dump layout, comment stripping) are tested without ROS at the end.
"""

from __future__ import annotations

import os
import re
import signal
import time
from pathlib import Path

import pytest
import yaml

from gnc_ros2cli import interface, param, service, values
from gnc_ros2cli.errors import CliError
from gnc_sim.lockstep import STRUCTURAL
from test_ros2cli import LineReader, popen_ros2, ros2, ros2_executable, stop

REPO = Path(__file__).resolve().parent.parent
MSG_DIR = REPO / 'ros2_ws' / 'src' / 'gnc_msgs' / 'msg'
CLOCK_SERVICES = {'/clock/pause': 'std_srvs/srv/Trigger', '/clock/resume': 'std_srvs/srv/Trigger',
                  '/clock/step': 'gnc_msgs/srv/StepClock'}
STEP_S = 0.1                      # the sim clock's default step
PLANT_OVERRIDES = {'inertia_kgm2': 0.004, 'seed': 7}
PLANT_DESCRIPTIONS = {'inertia_kgm2': 'Inertia about the spin (body z) axis [kg m^2]',
                      'seed': 'Seed of the disturbance stream'}


def start(env: dict[str, str], log: Path, *args: str):
    """``ros2 run ARGS`` with its output in ``log`` (a pipe nobody reads could fill and block)."""
    import subprocess
    with open(log, 'w') as out:
        return subprocess.Popen([ros2_executable(), 'run', *args], env=env, stdout=out,
                                stderr=subprocess.STDOUT)


def wait_for_services(env: dict[str, str], names: list[str], timeout_s: float) -> None:
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        listed = ros2(env, 'service', 'list', '--spin-time', '1').stdout.splitlines()
        if all(name in listed for name in names):
            return
    pytest.fail(f'services {names} did not appear within {timeout_s} s')


@pytest.fixture(scope='module')
def graph(ros_domain_factory, tmp_path_factory):
    """Environment of a domain holding a paused sim clock (/sim_clock) and a demo plant (/plant).

    Both must still run after the module's tests (their logs are in the failure message).
    """
    logs = tmp_path_factory.mktemp('graph')
    with ros_domain_factory() as lease:
        env = lease.env(dict(os.environ))
        clock = start(env, logs / 'clock.log', 'gnc_sim', 'sim_clock', '--ros-args',
                      '-p', 'end_s:=60.0', '-p', 'participants:=[x]', '-p', 'start_paused:=true',
                      '-p', 'ack_timeout_s:=600.0', '-p', 'startup_timeout_s:=600.0')
        plant = start(env, logs / 'plant.log', 'gnc_sim', 'demo_plant', '--ros-args',
                      *[a for k, v in PLANT_OVERRIDES.items() for a in ('-p', f'{k}:={v}')])
        try:
            wait_for_services(env, [*CLOCK_SERVICES, '/plant/get_parameters'], timeout_s=40.0)
            yield env
            assert (clock.poll(), plant.poll()) == (None, None), \
                (logs / 'clock.log').read_text() + (logs / 'plant.log').read_text()
        finally:
            stop(clock)
            stop(plant)


# Discovery ---------------------------------------------------------------------------------

@pytest.mark.ros
@pytest.mark.parametrize('argv, expected', [
    (('node', 'list'), '/plant\n/sim_clock\n'),
    (('topic', 'info', '/clock'),
     'Type: rosgraph_msgs/msg/Clock\nPublisher count: 1\nSubscription count: 1\n'),
    (('topic', 'info', '/clock/ack'),
     'Type: gnc_msgs/msg/TickAck\nPublisher count: 1\nSubscription count: 2\n'),   # the clock's two readers (gnc_sim.authority)
], ids=['node-list', 'topic-info-clock', 'topic-info-ack'])
def test_three_calls_against_a_live_graph_give_the_same_full_answer(graph, argv, expected):
    # Each call is a new participant that discovers the graph from scratch; it must wait until
    # every node's writers and readers are in (graph.CliNode.complete), not just for a quiet moment.
    answers = [ros2(graph, *argv) for _ in range(3)]
    assert [(a.returncode, a.stdout) for a in answers] == [(0, expected)] * 3, \
        [a.stderr for a in answers]


# ros2 service ------------------------------------------------------------------------------

@pytest.mark.ros
def test_service_list_and_type_show_the_clock_services(graph):
    # Two other participants: wait a full announcement period for a complete view (README).
    listed = ros2(graph, 'service', 'list', '-t', '--spin-time', '3.5')
    assert listed.returncode == 0, listed.stderr
    lines = listed.stdout.splitlines()
    for name, srv_type in CLOCK_SERVICES.items():
        assert f'{name} [{srv_type}]' in lines
    assert '/plant/set_parameters [rcl_interfaces/srv/SetParameters]' in lines
    assert lines == sorted(lines)
    typed = ros2(graph, 'service', 'type', '/clock/step')
    assert (typed.returncode, typed.stdout) == (0, 'gnc_msgs/srv/StepClock\n'), typed.stderr
    unknown = ros2(graph, 'service', 'type', '/clock/nope')
    assert unknown.returncode == 1 and unknown.stderr == "Unknown service '/clock/nope'\n"


def ros2_stdin(env, text: str, *args: str):
    import subprocess
    return subprocess.run([ros2_executable(), *args], env=env, input=text, capture_output=True,
                          text=True, timeout=60)


def call(env, name: str, srv_type: str, request: str = '{}'):
    """The response repr of one ``ros2 service call`` (and a check of the request line)."""
    result = ros2(env, 'service', 'call', name, srv_type, request)
    assert result.returncode == 0, result.stderr
    short = srv_type.replace('/srv/', '.srv.').replace('/', '.')
    # As ros2cli, a notice first when the service was not discovered at once (a loaded machine).
    stdout = result.stdout.removeprefix('waiting for service to become available...\n')
    assert stdout.startswith(f'requester: making request: {short}_Request(')
    head, response = stdout.split('\nresponse:\n')
    assert head.endswith(')\n') and response.endswith(')\n\n')
    assert response.startswith(f'{short}_Response(')
    return response.strip()


def step(env, ticks: int) -> tuple[str, float]:
    """(message, stamp [s]) of a /clock/step call; the stamp must agree with the message."""
    response = call(env, '/clock/step', 'gnc_msgs/srv/StepClock', f'{{ticks: {ticks}}}')
    match = re.fullmatch(r"gnc_msgs\.srv\.StepClock_Response\(success=True, message='(.*)', "
                         r'stamp=builtin_interfaces\.msg\.Time\(sec=(\d+), nanosec=(\d+)\)\)',
                         response)
    assert match, response
    stamp_s = int(match.group(2)) + int(match.group(3)) * 1e-9
    assert match.group(1) == f'stepping {ticks} ticks to t={stamp_s:.9f} s'
    return match.group(1), stamp_s


@pytest.mark.ros
def test_service_call_pauses_steps_and_resumes_the_clock(graph):
    assert "success=True, message='already paused at t=0.000000000 s'" in call(
        graph, '/clock/pause', 'std_srvs/srv/Trigger')
    refused = call(graph, '/clock/step', 'gnc_msgs/srv/StepClock', '{ticks: 0}')
    assert "success=False, message='ticks must be >= 1, got 0'" in refused
    _, first = step(graph, 2)
    _, second = step(graph, 3)
    assert second - first == pytest.approx(3 * STEP_S)   # the clock's own arithmetic
    assert "success=True, message='resumed at t=" in call(graph, '/clock/resume',
                                                          'std_srvs/srv/Trigger')
    running = call(graph, '/clock/step', 'gnc_msgs/srv/StepClock', '{ticks: 1}')
    assert "success=False, message='the clock is running: pause it first" in running
    assert "success=True, message='paused at t=" in call(graph, '/clock/pause',
                                                         'std_srvs/srv/Trigger')
    piped = ros2_stdin(graph, '{ticks: 0}\n', 'service', 'call', '/clock/step',
                       'gnc_msgs/srv/StepClock', '--stdin')
    assert piped.returncode == 0, piped.stderr
    assert 'StepClock_Request(ticks=0)' in piped.stdout and 'ticks must be >= 1' in piped.stdout


@pytest.mark.ros
@pytest.mark.parametrize('args, error', [
    (['/clock/nope', 'std_srvs/srv/Trigger', '--timeout', '1'], "Unknown service '/clock/nope'"),
    (['/clock/step', 'std_srvs/srv/Trigger'],
     "Service '/clock/step' has type [gnc_msgs/srv/StepClock], not [std_srvs/srv/Trigger]"),
    (['/clock/step', 'gnc_msgs/srv/Nope'], "The passed service type is invalid: "
                                           "'gnc_msgs/srv/Nope'"),
    (['/clock/step', 'gnc_msgs/srv/StepClock', '{ticks: 2'], 'The passed value is not valid '
                                                             'YAML'),
    (['/clock/step', 'gnc_msgs/srv/StepClock', '{tick: 2}'],
     "Failed to populate field: field 'tick': StepClock_Request has no field 'tick'"),
    (['/clock/step', 'gnc_msgs/srv/StepClock', '{ticks: -1}'],
     "Failed to populate field: field 'ticks': -1 is out of the range of uint64"),
])
def test_service_call_of_bad_input_fails_naming_the_problem(graph, args, error):
    result = ros2(graph, 'service', 'call', *args)
    assert result.returncode == 1
    assert error in result.stderr and 'Traceback' not in result.stderr
    assert 'response:' not in result.stdout


# ros2 param --------------------------------------------------------------------------------

@pytest.mark.ros
def test_param_list_shows_the_declared_parameters_of_one_node_or_all(graph):
    one = ros2(graph, 'param', 'list', 'plant')
    assert one.returncode == 0, one.stderr
    names = [line[2:] for line in one.stdout.splitlines()]
    assert one.stdout.splitlines() == [f'  {n}' for n in sorted(names)]
    assert {'inertia_kgm2', 'seed', 'field_body_t', 'use_sim_time'} <= set(names)
    typed = ros2(graph, 'param', 'list', '/plant', '--param-type')
    assert '  inertia_kgm2 (type: double)\n' in typed.stdout
    assert '  field_body_t (type: double array)\n' in typed.stdout
    every = ros2(graph, 'param', 'list', '--spin-time', '3.5')
    assert every.returncode == 0, every.stderr
    lines = every.stdout.splitlines()
    assert '/plant:' in lines and '/sim_clock:' in lines
    assert lines[lines.index('/sim_clock:') + 1:].count('  start_paused') == 1


@pytest.mark.ros
def test_param_get_prints_the_node_values_with_their_type(graph):
    for name, expected in (('inertia_kgm2', 'Double value is: 0.004'),
                           ('seed', 'Integer value is: 7'),
                           ('field_body_t', 'Double values are: [2e-05, 1e-05, -3e-05]'),
                           ('participant_name', 'String value is: plant')):
        result = ros2(graph, 'param', 'get', 'plant', name)
        assert (result.returncode, result.stdout) == (0, expected + '\n'), result.stderr
    bare = ros2(graph, 'param', 'get', '/sim_clock', 'end_s', '--hide-type')
    assert (bare.returncode, bare.stdout) == (0, '60.0\n'), bare.stderr


@pytest.mark.ros
def test_param_describe_prints_the_node_descriptors(graph):
    result = ros2(graph, 'param', 'describe', 'plant', 'inertia_kgm2', 'seed')
    assert result.returncode == 0, result.stderr
    assert result.stdout == (
        'Parameter name: inertia_kgm2\n  Type: double\n'
        f"  Description: {PLANT_DESCRIPTIONS['inertia_kgm2']}\n"
        f'  Constraints:\n    Additional constraints: {STRUCTURAL}\n'
        'Parameter name: seed\n  Type: integer\n'
        f"  Description: {PLANT_DESCRIPTIONS['seed']}\n"
        f'  Constraints:\n    Additional constraints: {STRUCTURAL}\n')


@pytest.mark.ros
def test_param_dump_prints_every_value_as_a_parameter_file(graph):
    from gnc_sim.demo.dynamics import PlantParams
    result = ros2(graph, 'param', 'dump', 'plant')
    assert result.returncode == 0, result.stderr
    assert result.stdout.startswith('/plant:\n  ros__parameters:\n')
    dumped = yaml.safe_load(result.stdout)['/plant']['ros__parameters']
    defaults = PlantParams()
    assert dumped['inertia_kgm2'] == PLANT_OVERRIDES['inertia_kgm2']
    assert dumped['seed'] == PLANT_OVERRIDES['seed']
    assert dumped['initial_rate_radps'] == defaults.initial_rate_radps
    assert dumped['field_body_t'] == list(defaults.field_body_t)
    assert dumped['use_sim_time'] is False


@pytest.mark.ros
def test_param_set_reports_the_node_answer(graph):
    refused = ros2(graph, 'param', 'set', 'plant', 'inertia_kgm2', '0.5')
    assert refused.returncode == 1 and refused.stdout == ''
    assert refused.stderr == ("Setting parameter failed: parameter 'inertia_kgm2' is "
                              f'{STRUCTURAL}\n')
    after = ros2(graph, 'param', 'get', 'plant', 'inertia_kgm2', '--hide-type')
    assert after.stdout == '0.004\n'          # the node kept its value
    # use_sim_time is rclpy's own parameter: the plant refuses it as structural as well.
    sim_time = ros2(graph, 'param', 'set', 'plant', 'use_sim_time', 'false')
    assert (sim_time.returncode, sim_time.stderr) == (
        1, f"Setting parameter failed: parameter 'use_sim_time' is {STRUCTURAL}\n")


@pytest.mark.ros
@pytest.mark.parametrize('args, error', [
    (['get', 'no_such_node', 'seed', '--timeout', '1'], "Node not found: '/no_such_node'"),
    (['list', '/no_such_node', '--timeout', '1'], "Node not found: '/no_such_node'"),
    (['get', 'plant', 'no_such_param'], "Parameter not set: node '/plant' has no parameter "
                                        "'no_such_param'"),
    (['describe', 'plant', 'no_such_param'], "Parameter not set: node '/plant' has no "
                                             "parameter 'no_such_param'"),
])
def test_param_of_an_unknown_node_or_parameter_fails_naming_it(graph, args, error):
    result = ros2(graph, 'param', *args)
    assert result.returncode == 1 and result.stdout == ''
    assert error in result.stderr and 'Traceback' not in result.stderr


# ros2 topic pub ----------------------------------------------------------------------------

@pytest.mark.ros
def test_topic_pub_once_is_received_by_an_echo(graph):
    topic = '/cli_test/dipole'
    echo = popen_ros2(graph, 'topic', 'echo', topic, '--once')
    try:
        # A generous bound on the wait for the echo (it ends as soon as the echo matches).
        pub = ros2(graph, 'topic', 'pub', '--once', '--max-wait-time-secs', '20', topic,
                   'gnc_msgs/msg/DipoleCommand',
                   '{header: {frame_id: body}, dipole_body_am2: {x: 1, y: -2.5e-3}, '
                   'saturated: [true, false, true]}')
        assert pub.returncode == 0, pub.stderr
        assert pub.stdout.splitlines()[:3] == [
            'Waiting for at least 1 matching subscription(s)...', 'publisher: beginning loop',
            "publishing #1: gnc_msgs.msg.DipoleCommand(header=std_msgs.msg.Header(stamp="
            "builtin_interfaces.msg.Time(sec=0, nanosec=0), frame_id='body'), dipole_body_am2="
            'geometry_msgs.msg.Vector3(x=1.0, y=-0.0025, z=0.0), saturated=[True, False, True])']
        assert 'WARNING' not in pub.stderr      # it did find the echo before publishing
        assert echo.wait(timeout=20) == 0
        received = yaml.safe_load(echo.stdout.read().split('---\n')[0])
    finally:
        stop(echo)
    assert received['header']['frame_id'] == 'body'
    assert received['dipole_body_am2'] == {'x': 1.0, 'y': -0.0025, 'z': 0.0}
    assert received['saturated'] == [True, False, True]


@pytest.mark.ros
def test_topic_pub_times_publishes_that_many_at_the_rate(graph):
    topic = '/cli_test/counted'
    echo = popen_ros2(graph, 'topic', 'echo', topic, '--field', 'spacecraft')
    try:
        started = time.monotonic()
        pub = ros2(graph, 'topic', 'pub', '-t', '3', '-r', '5', '--max-wait-time-secs', '20',
                   topic, 'gnc_msgs/msg/OrbitState', 'spacecraft: servicer')
        assert pub.returncode == 0, pub.stderr
        assert time.monotonic() - started >= 2 * 0.2     # 3 messages at 5 Hz: 0.4 s at least
        assert [line.split(':')[0] for line in pub.stdout.splitlines()
                if line.startswith('publishing')] == ['publishing #1', 'publishing #2',
                                                      'publishing #3']
        assert LineReader(echo.stdout).documents(3, timeout_s=10.0) == ['servicer\n'] * 3
    finally:
        stop(echo)


@pytest.mark.ros
def test_topic_pub_once_without_a_subscriber_waits_a_bounded_time_then_publishes(ros_env):
    started = time.monotonic()
    pub = ros2(ros_env, 'topic', 'pub', '--once', '--max-wait-time-secs', '1', '/cli_test/none',
               'std_msgs/msg/String', 'data: alone')
    assert pub.returncode == 0, pub.stderr
    assert 1.0 <= time.monotonic() - started < 20.0
    assert pub.stderr == ("WARNING: 0 matching subscription(s) on '/cli_test/none' after 1.0 s; "
                          'publishing anyway\n')
    assert "publishing #1: std_msgs.msg.String(data='alone')" in pub.stdout


@pytest.mark.ros
def test_topic_pub_without_once_publishes_at_the_rate_until_ctrl_c(ros_env):
    pub = popen_ros2(ros_env, 'topic', 'pub', '/cli_test/stream', 'std_msgs/msg/String',
                     'data: hi', '-r', '10')
    try:
        lines = LineReader(pub.stdout)
        assert lines.next_line(timeout_s=20.0) == 'publisher: beginning loop\n'  # no wait: -w 0
        for k in (1, 2):
            assert lines.next_line(timeout_s=5.0) == \
                f"publishing #{k}: std_msgs.msg.String(data='hi')\n"
            assert lines.next_line(timeout_s=5.0) == '\n'
        pub.send_signal(signal.SIGINT)
        assert pub.wait(timeout=10) == 130
        assert 'Traceback' not in pub.stderr.read()
    finally:
        stop(pub)


@pytest.mark.parametrize('args, code, error', [
    (['/x', 'gnc_msgs/msg/DipoleCommand', '{saturated: [1, true, false]}'], 1,
     "Failed to populate field: field 'saturated.0': expected true or false, got 1"),
    (['/x', 'gnc_msgs/msg/DipoleCommand', 'just text'], 1,
     'The passed value needs to be a dictionary in YAML format'),
    (['/x', 'gnc_msgs/msg/DipoleCommand', '{a: [}'], 1, 'The passed value is not valid YAML'),
    (['/x', 'gnc_msgs/msg/NoSuchType'], 1, "The passed message type 'gnc_msgs/msg/NoSuchType' "
                                          'is invalid'),
    (['--once', '-t', '2', '/x', 'gnc_msgs/msg/DipoleCommand'], 2, 'not allowed with'),
])
def test_topic_pub_of_bad_input_fails_before_publishing(ros_env, args, code, error):
    result = ros2(ros_env, 'topic', 'pub', *args)
    assert result.returncode == code
    assert error in result.stderr and 'Traceback' not in result.stderr
    assert 'publishing' not in result.stdout


# ros2 interface ----------------------------------------------------------------------------

EXPANSIONS = {'std_msgs/Header header': ['\tbuiltin_interfaces/Time stamp', '\t\tint32 sec',
                                         '\t\tuint32 nanosec', '\tstring frame_id'],
              'geometry_msgs/Vector3 position_eci_m': ['\tfloat64 x', '\tfloat64 y',
                                                       '\tfloat64 z'],
              'geometry_msgs/Vector3 velocity_eci_mps': ['\tfloat64 x', '\tfloat64 y',
                                                         '\tfloat64 z']}


def test_interface_show_prints_the_definition_with_nested_types_expanded():
    source = (MSG_DIR / 'OrbitState.msg').read_text().splitlines()
    expected = [out for line in source for out in [line, *EXPANSIONS.get(line, [])]]
    result = ros2(dict(os.environ), 'interface', 'show', 'gnc_msgs/msg/OrbitState')
    assert result.returncode == 0, result.stderr
    assert result.stdout.splitlines() == expected
    bare = ros2(dict(os.environ), 'interface', 'show', 'gnc_msgs/msg/OrbitState', '--no-comments')
    assert bare.stdout.splitlines() == [line for line in expected
                                        if line.strip() and not line.startswith('#')]
    srv = ros2_stdin(dict(os.environ), 'gnc_msgs/srv/StepClock\n', 'interface', 'show', '-',
                     '--no-comments')          # as `ros2 service type /clock/step | ...`
    assert srv.stdout == ('uint64 ticks\n---\nbool success\nstring message\n'
                          'builtin_interfaces/Time stamp\n\tint32 sec\n\tuint32 nanosec\n')


@pytest.mark.parametrize('name, error', [
    ('gnc_msgs/msg/NoSuchType', "Could not find the interface 'gnc_msgs/msg/NoSuchType'"),
    ('no_such_pkg/msg/X', "Unknown package 'no_such_pkg'"),
    ('OrbitState', "Invalid name 'OrbitState'. Expected three parts separated by '/'"),
])
def test_interface_show_of_an_unknown_type_fails_naming_it(name, error):
    result = ros2(dict(os.environ), 'interface', 'show', name)
    assert result.returncode == 1 and result.stdout == ''
    assert error in result.stderr and 'Traceback' not in result.stderr


def test_interface_list_shows_the_installed_interfaces_by_kind():
    result = ros2(dict(os.environ), 'interface', 'list')
    assert result.returncode == 0, result.stderr
    text = result.stdout
    assert text.index('Messages:\n') < text.index('Services:\n') < text.index('Actions:\n')
    messages = text[:text.index('Services:\n')].splitlines()
    for msg in MSG_DIR.glob('*.msg'):
        assert f'    gnc_msgs/msg/{msg.stem}' in messages
    assert '    std_srvs/srv/Trigger\n' in text and '    gnc_msgs/srv/StepClock\n' in text
    only = ros2(dict(os.environ), 'interface', 'list', '-s')
    assert only.stdout.startswith('Services:\n') and 'Messages:' not in only.stdout


# Pure parts --------------------------------------------------------------------------------

def test_yaml_values_fill_nested_fields_with_ros2cli_conversions():
    from gnc_msgs.msg import DipoleCommand
    msg = values.filled(DipoleCommand, '{header: {frame_id: body}, dipole_body_am2: {x: 1}, '
                                       'saturated: [true, false, true]}')
    assert msg.header.frame_id == 'body' and msg.dipole_body_am2.x == 1.0
    assert isinstance(msg.dipole_body_am2.x, float) and list(msg.saturated) == [True, False, True]
    from builtin_interfaces.msg import Time
    stamped = values.filled(DipoleCommand, 'header: auto', now=lambda: Time(sec=5, nanosec=7))
    assert (stamped.header.stamp.sec, stamped.header.stamp.nanosec) == (5, 7)
    for text, problem in (('{saturated: [true]}', "field 'saturated': expected exactly 3 "
                                                  'elements, got 1'),
                          ('{dipole_body_am2: {x: abc}}', "field 'dipole_body_am2.x': expected a "
                                                          'number'),
                          ('header: auto', "field 'header': expected a dictionary")):
        with pytest.raises(CliError, match=re.escape(problem)):
            values.filled(DipoleCommand, text)       # no clock given: 'auto' is not a keyword
    assert values.element_type('sequence<geometry_msgs/Vector3>') == (
        'geometry_msgs/Vector3', ('at most', None))
    assert values.element_type('sequence<double, 4>') == ('double', ('at most', 4))
    assert values.element_type('boolean[3]') == ('boolean', ('exactly', 3))
    assert values.element_type('string<=8') == ('string<=8', None)


def test_param_dump_layout_and_set_answers():
    text = param.dump_text('/n', [('b', 1.5), ('a.y', [1, 2]), ('a.x', 'on')])
    assert text == ("/n:\n  ros__parameters:\n    a:\n      x: 'on'\n      y:\n      - 1\n"
                    '      - 2\n    b: 1.5\n')
    from rcl_interfaces.msg import ParameterType, SetParametersResult
    assert param.set_result_text(SetParametersResult(successful=True)) == (
        'Set parameter successful', True)
    assert param.set_result_text(SetParametersResult(successful=False, reason='no')) == (
        'Setting parameter failed: no', False)
    assert param.guessed_value('a: b: c').type == ParameterType.PARAMETER_STRING
    assert param.guessed_value('[1.0, 2.0]').type == ParameterType.PARAMETER_DOUBLE_ARRAY
    assert param.absolute_node_name('plant') == '/plant'


def test_interface_comment_stripping_and_service_type_names():
    spec = interface.parse_line('p', 'T', 'uint64 ticks  # how many')
    assert interface.shown_text('uint64 ticks  # how many', spec, comments=False) == 'uint64 ticks'
    assert interface.shown_text('# only', interface.parse_line('p', 'T', '# only'), False) is None
    assert interface.shown_text('', interface.parse_line('p', 'T', ''), True) == ''
    assert interface.nested_type(interface.parse_line('geometry_msgs', 'T', 'Vector3 v')) == \
        'geometry_msgs/msg/Vector3'
    assert service.full_type_name('std_srvs/Trigger') == 'std_srvs/srv/Trigger'
    with pytest.raises(CliError):
        service.service_class('std_msgs/msg/String')
