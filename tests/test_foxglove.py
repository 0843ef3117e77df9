"""The live view (``./gnc run --foxglove``): a real run serving its topics over the Foxglove
WebSocket protocol, read by a real WebSocket client (the ``websockets`` package) on loopback.

The client speaks the protocol as the Foxglove app does (subprotocol ``foxglove.sdk.v1``, the
only one foxglove-sdk 0.30 accepts; the same messages as the older ``foxglove.websocket.v1``:
serverInfo, advertise, subscribe, binary message data), so what it decodes is what the app
would see. Every run is bounded (paced clock, short end time, timeouts on every wait).
"""

from __future__ import annotations

import json
import math
import os
import socket
import struct
import subprocess
import sys
import time
from pathlib import Path

import pytest

from gnc_sim import msgconv
from gnc_sim.orchestrator import bag as bag_mod
from gnc_sim.orchestrator import cli, live, load_scenario, run_scenario
from gnc_sim.orchestrator.recorder import read_csv

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
SUBPROTOCOL = 'foxglove.sdk.v1'          # what the current Foxglove app offers
MESSAGE_DATA = 0x01                      # binary opcode of a message (ws-protocol spec)
WAIT_S = 60.0                            # longest wait for anything from the server
RUN_TIMEOUT_S = 120.0
ATTITUDE = '/demo/attitude_state'
ATTITUDE_TYPE = 'gnc_msgs/msg/AttitudeState'
MESSAGES = 5                             # messages taken from each subscribed channel
UNKNOWN_CHANNEL = 'Unknown channel ID'   # the server's status error for a subscription too early
MAX_RETRIES = 20
# Types of the mission's recorded topics that scenarios/mission.yaml leaves to discovery.
DERIVED_SOURCES = {'/attitude/state': 'gnc_msgs/msg/AttitudeState',
                   '/attitude/dipole_command': 'gnc_msgs/msg/DipoleCommand',
                   '/servicer/orbit_state': 'gnc_msgs/msg/OrbitState',
                   '/target/orbit_state': 'gnc_msgs/msg/OrbitState'}


def start_run(tmp_path: Path, scenario: str, *sets: str) -> tuple[subprocess.Popen, str, Path]:
    """``./gnc run SCENARIO --foxglove 0`` as a process; returns it, the banner it printed, the
    run folder. Port 0: the server takes a free port and the banner names it (no race for a port)."""
    out = tmp_path / 'run'
    args = [sys.executable, '-m', 'gnc_sim.orchestrator', 'run', scenario, '--out', str(out),
            '--no-progress', '--foxglove', '0']
    for item in sets:
        args += ['--set', item]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env=dict(os.environ))
    deadline = time.monotonic() + WAIT_S
    lines = []
    while time.monotonic() < deadline:
        line = proc.stderr.readline()
        if not line:
            break
        lines.append(line)
        if line.startswith('foxglove: live view on ws://127.0.0.1:'):
            return proc, line.strip(), out
    proc.kill()
    raise AssertionError(f'no live view banner; stderr: {"".join(lines)}')


def finish_run(proc: subprocess.Popen) -> str:
    """Wait for the run to end by itself; its exit code must be 0."""
    try:
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        raise
    assert proc.returncode == 0, err
    return err


def channels_until(ws, topics: set[str]) -> dict[str, dict]:
    """Read the server's text messages until every topic in ``topics`` is advertised."""
    found: dict[str, dict] = {}
    deadline = time.monotonic() + WAIT_S
    while not topics <= found.keys():
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(frame, str):
            document = json.loads(frame)
            if document['op'] == 'advertise':
                found.update({c['topic']: c for c in document['channels']})
    return found


def take(ws, channels: dict[str, dict], count: int) -> dict[str, list[tuple[int, bytes]]]:
    """Subscribe to ``channels`` and collect ``count`` messages of each: (log time, payload).

    foxglove-sdk 0.30 may send a channel's advertisement a moment before the channel is in the
    client's table, so a subscription sent at once can be answered by a status error 'Unknown
    channel ID: N'; that subscription is sent again (a few times, a little later)."""
    by_channel = {c['id']: (sub_id, topic)
                  for sub_id, (topic, c) in enumerate(sorted(channels.items()), start=1)}
    for channel_id in by_channel:
        _subscribe(ws, by_channel[channel_id][0], channel_id)
    topics = {sub_id: topic for sub_id, topic in by_channel.values()}
    got: dict[str, list] = {topic: [] for topic in channels}
    retries = 0
    deadline = time.monotonic() + WAIT_S
    while any(len(v) < count for v in got.values()):
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(frame, bytes) and frame[0] == MESSAGE_DATA:
            sub_id, log_ns = struct.unpack_from('<IQ', frame, 1)
            got[topics[sub_id]].append((log_ns, frame[13:]))
        elif isinstance(frame, str) and UNKNOWN_CHANNEL in frame and retries < MAX_RETRIES:
            channel_id = int(json.loads(frame)['message'].rsplit(':', 1)[1])
            retries += 1
            time.sleep(0.1)
            _subscribe(ws, by_channel[channel_id][0], channel_id)
    return got


def _subscribe(ws, sub_id: int, channel_id: int) -> None:
    ws.send(json.dumps({'op': 'subscribe', 'subscriptions': [{'id': sub_id,
                                                              'channelId': channel_id}]}))


def connection_graph(ws) -> dict[str, dict[str, list[str]]]:
    """Subscribe to the connection graph; the first update that names topics, as
    {'published': {topic: node ids}, 'subscribed': {topic: node ids}}."""
    ws.send(json.dumps({'op': 'subscribeConnectionGraph'}))
    deadline = time.monotonic() + WAIT_S
    while True:
        frame = ws.recv(timeout=max(0.1, deadline - time.monotonic()))
        if isinstance(frame, str) and json.loads(frame)['op'] == 'connectionGraphUpdate':
            update = json.loads(frame)
            if update['publishedTopics']:
                return {'published': {t['name']: t['publisherIds'] for t in update['publishedTopics']},
                        'subscribed': {t['name']: t['subscriberIds']
                                       for t in update['subscribedTopics']}}


def plain(value) -> str:
    """A field value as the CSV writes it."""
    return repr(value) if isinstance(value, float) else str(value)


@pytest.fixture(scope='module')
def demo_live(tmp_path_factory):
    """The demo in paced mode (20 s of sim time, about 20 s of wall time) with the live view,
    a client connected while it runs; the advertised channels and the messages taken."""
    from websockets.sync.client import connect
    tmp = tmp_path_factory.mktemp('foxglove')
    proc, banner, out = start_run(tmp, 'demo', 'sim_clock.mode=paced', 'sim_clock.end_s=20.0')
    url = banner.split()[4]
    try:
        with connect(url, subprotocols=[SUBPROTOCOL], open_timeout=WAIT_S) as ws:
            info = json.loads(ws.recv(timeout=WAIT_S))
            rate = live.rate_topic(ATTITUDE)
            channels = channels_until(ws, {ATTITUDE, rate, '/demo/dipole_command', '/clock'})
            messages = take(ws, {t: channels[t] for t in (ATTITUDE, rate)}, MESSAGES)
            graph = connection_graph(ws)
            subprotocol = ws.subprotocol
    except Exception as exc:
        proc.kill()
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
        raise AssertionError(f'live view client failed: {exc!r}; the run said:\n{err}') from exc
    stderr = finish_run(proc)
    return {'info': info, 'channels': channels, 'messages': messages, 'out': out,
            'stderr': stderr, 'url': url, 'banner': banner, 'subprotocol': subprotocol,
            'graph': graph}


def test_server_info_and_loopback(demo_live):
    assert demo_live['subprotocol'] == SUBPROTOCOL
    assert demo_live['info']['op'] == 'serverInfo'
    assert demo_live['info']['name'] == live.SERVER_NAME
    assert 'time' in demo_live['info']['capabilities']     # the app's clock follows sim time
    assert 'connectionGraph' in demo_live['info']['capabilities']


def test_connection_graph_names_the_nodes(demo_live):
    """The Topic Graph panel's data: which node publishes and which subscribes to what."""
    graph = demo_live['graph']
    assert graph['published'][ATTITUDE] == ['/plant']
    assert graph['published']['/demo/dipole_command'] == ['/controller']
    assert sorted(graph['subscribed'][ATTITUDE]) == ['/controller', '/recorder']
    assert sorted(graph['subscribed']['/demo/dipole_command']) == ['/plant', '/recorder']


def test_every_bagged_topic_is_advertised_with_its_ros2msg_schema(demo_live):
    """Each topic of the run's bags is a channel: cdr messages, the bag's ros2msg schema."""
    results = json.loads((demo_live['out'] / 'results.json').read_text())
    bagged = {t: d['type'] for b in results['bags'].values() for t, d in b['topics'].items()}
    channels = demo_live['channels']
    for topic in (ATTITUDE, '/demo/dipole_command', '/clock'):
        type_name = bagged[topic]
        channel = channels[topic]
        assert channel['encoding'] == 'cdr'
        assert channel['schemaEncoding'] == 'ros2msg'
        assert channel['schemaName'] == type_name
        assert channel['schema'] == bag_mod.message_definition(type_name)


def test_forwarded_messages_decode_to_the_csv_rows(demo_live):
    """The CDR bytes received decode (rclpy) to the values the CSV has for the same stamp, and
    each log time is the message's sim stamp, as in the bag."""
    from rclpy.serialization import deserialize_message
    msg_type = msgconv.import_message_type(ATTITUDE_TYPE)
    rows = {(r['header.stamp.sec'], r['header.stamp.nanosec']): r
            for r in read_csv(demo_live['out'] / 'demo__attitude_state.csv')}
    received = demo_live['messages'][ATTITUDE]
    assert len(received) == MESSAGES
    for log_ns, payload in received:
        msg = deserialize_message(payload, msg_type)
        assert log_ns == msgconv.stamp_ns(msg.header.stamp)
        row = rows[(str(msg.header.stamp.sec), str(msg.header.stamp.nanosec))]
        flat = msgconv.flatten(msg)
        assert flat.keys() == row.keys()
        assert {k: plain(v) for k, v in flat.items()} == row


def test_derived_rate_is_the_norm_of_the_recorded_rate(demo_live):
    rows = {round(int(r['header.stamp.sec']) + int(r['header.stamp.nanosec']) / 1e9, 9): r
            for r in read_csv(demo_live['out'] / 'demo__attitude_state.csv')}
    channel = demo_live['channels'][live.rate_topic(ATTITUDE)]
    assert channel['encoding'] == 'json' and channel['schemaEncoding'] == 'jsonschema'
    for log_ns, payload in demo_live['messages'][live.rate_topic(ATTITUDE)]:
        derived = json.loads(payload)
        row = rows[round(log_ns / 1e9, 9)]
        w = [float(row[f'angular_velocity_body_radps.{axis}']) for axis in 'xyz']
        assert derived['omega_norm_radps'] == pytest.approx(math.sqrt(sum(c * c for c in w)),
                                                            rel=1e-12)


def test_banner_and_clean_end(demo_live):
    """The run printed how to open the view, ended ok, and the server is gone afterwards."""
    url = demo_live['url']
    assert f'Foxglove app: Open connection > Foxglove WebSocket > {url}' in demo_live['banner']
    assert 'run ok' in demo_live['stderr']
    port = int(demo_live['url'].rsplit(':', 1)[1])
    with socket.socket() as probe:
        assert probe.connect_ex(('127.0.0.1', port)) != 0     # nothing listens any more


def test_port_in_use_is_refused_before_the_run_starts(tmp_path):
    """A port another program listens on: LiveViewError naming it, no run folder; the command
    line says so and exits 2 (nothing was started)."""
    with socket.socket() as taken:
        taken.bind(('127.0.0.1', 0))
        taken.listen()
        port = taken.getsockname()[1]
        with pytest.raises(live.LiveViewError, match=f'cannot serve on 127.0.0.1:{port}'):
            run_scenario('demo', out=tmp_path / 'api', progress=False, foxglove=port)
        assert not (tmp_path / 'api').exists()
        code = cli.main(['run', 'demo', '--out', str(tmp_path / 'cli'), '--foxglove', str(port)])
        assert code == cli.USAGE_ERROR
        assert not (tmp_path / 'cli').exists()


def test_orbit_scenario_gives_the_relative_state_and_the_scene(tmp_path):
    """orbit-coast (servicer and target), paced at 300x: /live/relative is the distance and
    relative speed of the two recorded states of the same stamp; /live/orbit_scene is a
    foxglove.SceneUpdate channel that delivers messages."""
    from websockets.sync.client import connect
    proc, banner, out = start_run(tmp_path, 'orbit-coast', 'sim_clock.mode=paced',
                                  'sim_clock.real_time_factor=300.0', 'sim_clock.end_s=3000.0')
    try:
        with connect(banner.split()[4], subprotocols=[SUBPROTOCOL], open_timeout=WAIT_S) as ws:
            wanted = {live.RELATIVE_TOPIC, live.SCENE_TOPIC}
            channels = {t: c for t, c in channels_until(ws, wanted).items() if t in wanted}
            messages = take(ws, channels, MESSAGES)
    except Exception as exc:
        proc.kill()
        _, err = proc.communicate(timeout=RUN_TIMEOUT_S)
        raise AssertionError(f'live view client failed: {exc!r}; the run said:\n{err}') from exc
    finish_run(proc)
    scene = channels[live.SCENE_TOPIC]
    assert (scene['schemaName'], scene['encoding']) == ('foxglove.SceneUpdate', 'protobuf')
    assert len(messages[live.SCENE_TOPIC]) == MESSAGES
    states = {name: {(r['header.stamp.sec'], r['header.stamp.nanosec']): r
                     for r in read_csv(out / f'{name}__orbit_state.csv')}
              for name in ('servicer', 'target')}
    for log_ns, payload in messages[live.RELATIVE_TOPIC]:
        key = (str(log_ns // 1_000_000_000), str(log_ns % 1_000_000_000))
        s, t = states['servicer'][key], states['target'][key]
        r = [float(s[f'position_eci_m.{a}']) - float(t[f'position_eci_m.{a}']) for a in 'xyz']
        v = [float(s[f'velocity_eci_mps.{a}']) - float(t[f'velocity_eci_mps.{a}']) for a in 'xyz']
        derived = json.loads(payload)
        assert derived['distance_m'] == pytest.approx(math.hypot(*r), rel=1e-12)
        assert derived['relative_speed_mps'] == pytest.approx(math.hypot(*v), rel=1e-12)


def _layout_paths(layout: dict) -> list[str]:
    """Every message path a panel of the app layout reads."""
    paths = []
    for config in layout['configById'].values():
        paths += [series['value'] for series in config.get('paths', [])]
        if 'topicPath' in config:
            paths.append(config['topicPath'])
        paths += list(config.get('topics', {}))
    return paths


def _split_path(path: str, topics: list[str]) -> tuple[str, list[str]]:
    """'/attitude/dipole_command.dipole_body_am2.x' -> the longest topic it starts with, fields."""
    topic = max((t for t in topics if path == t or path.startswith(t + '.')), key=len)
    rest = path[len(topic) + 1:]
    return topic, rest.split('.') if rest else []


def test_mission_layout_is_generated_and_reads_what_the_mission_publishes():
    """The committed layout files are what tools/foxglove/make_layout.py writes, and every path
    in the app layout names a topic the mission records (or the live view derives from them)
    and fields its message type (or the derived topic's JSON schema) has."""
    sys.path.insert(0, str(REPO / 'tools' / 'foxglove'))
    try:
        import make_layout
    finally:
        sys.path.pop(0)
    assert make_layout.main(['--check']) == 0
    spec = load_scenario('mission')
    types = {r.topic: r.type or DERIVED_SOURCES.get(r.topic) for r in spec.record}
    derived = {live.rate_topic('/attitude/state'): live.RATE_SCHEMA,
               live.RELATIVE_TOPIC: live.RELATIVE_SCHEMA, live.SCENE_TOPIC: None}
    assert make_layout.RATE == live.rate_topic('/attitude/state')
    assert (make_layout.RELATIVE, make_layout.SCENE) == (live.RELATIVE_TOPIC, live.SCENE_TOPIC)
    assert make_layout.SCENE_FRAME == live.SCENE_FRAME
    layout = json.loads(make_layout.APP_FILE.read_text())
    for path in _layout_paths(layout):
        topic, fields = _split_path(path, list(types) + list(derived))
        if topic in derived:
            schema = derived[topic]
            assert not fields or fields[0] in schema['properties'], path
            continue
        msg_type = msgconv.import_message_type(types[topic])
        for name in fields:
            field_types = msg_type.get_fields_and_field_types()
            assert name in field_types, path
            if field_types[name].startswith(('double', 'float')):
                break
            msg_type = msgconv.import_message_type(field_types[name].replace('/', '/msg/', 1))
