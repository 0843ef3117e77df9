"""The rosbag2 bags of a run, read back by two independent readers (real runs, real ROS).

Each run is a short demo (5 s of sim time, 51 ticks) through the orchestrator. The bags are read
with ``rosbags.rosbag2.Reader`` (metadata.yaml and the MCAP file; messages deserialized with types
built from the definitions embedded in the bag) and with the ``mcap`` library's reader and
mcap-ros2-support's decoder, and every message is checked against the CSV row the recorder wrote
from the same bytes.
"""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from gnc_sim.orchestrator import ScenarioError, load_scenario, run_scenario
from gnc_sim.orchestrator import bag as bag_mod
from gnc_sim.orchestrator.recorder import read_csv

pytestmark = pytest.mark.ros

REPO = Path(__file__).resolve().parent.parent
DEMO = REPO / 'scenarios' / 'demo.yaml'
DATA = {'/demo/attitude_state': 'gnc_msgs/msg/AttitudeState',
        '/demo/dipole_command': 'gnc_msgs/msg/DipoleCommand'}
TICKS = 51                     # 5 s in 0.1 s steps, tick 0 included


def scenario(tmp_path: Path, name: str, **head) -> Path:
    """The demo scenario shortened to 5 s; ``head`` overrides keys of its ``scenario`` section."""
    document = yaml.safe_load(DEMO.read_text())
    document['sim_clock']['ros__parameters']['end_s'] = 5.0
    document['scenario'].update(head)
    path = tmp_path / f'{name}.yaml'
    path.write_text(yaml.safe_dump(document, sort_keys=False))
    return path


@pytest.fixture(scope='module')
def runs(tmp_path_factory):
    """Two runs of the same scenario and seed (one process per node), then the results."""
    base = tmp_path_factory.mktemp('bags')
    # /diagnostics recorded to CSV too: several nodes publish it at one sim time (their final
    # counts), in an arrival order that is the machine's
    path = scenario(base, 'twice', record=[*DATA, '/diagnostics'])
    done = [run_scenario(path, out=base / f'run{i}', progress=False) for i in (1, 2)]
    for result in done:
        assert result.ok, result.results.get('failure')
    return done


def plain(value):
    """A decoded field (rosbags dataclass, mcap_ros2 object, numpy scalar) -> a CSV cell."""
    if hasattr(value, 'item'):
        value = value.item()
    if isinstance(value, float):
        return repr(value)
    return str(value)


def is_struct(value) -> bool:
    """A nested message: a rosbags dataclass or an mcap_ros2 object with slots."""
    return hasattr(value, '__dataclass_fields__') or (
        hasattr(value, '__slots__') and not hasattr(value, 'item')
        and not isinstance(value, (str, bytes)))


def flatten(msg, prefix: str = '') -> dict[str, str]:
    """Decoded message -> {'header.stamp.sec': '0', ...}, the CSV's columns (msgconv.flatten)."""
    row: dict[str, str] = {}
    names = [n for n in getattr(msg, '__dataclass_fields__', None) or msg.__slots__
             if not n.startswith('_')]
    for name in names:
        value = getattr(msg, name)
        key = f'{prefix}{name}'
        if is_struct(value):
            row.update(flatten(value, f'{key}.'))
        elif isinstance(value, (list, tuple)) or getattr(value, 'ndim', 0) == 1:
            row.update({f'{key}.{i}': plain(v) for i, v in enumerate(value)})
        else:
            row[key] = plain(value)
    return row


def read_rosbags(folder: Path) -> tuple[dict, list[tuple[str, int, bytes, dict]]]:
    """rosbags: ({topic: (type, count in metadata, definition)}, [(topic, log ns, data, row)])."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore, get_types_from_msg
    store = get_typestore(Stores.EMPTY)
    with Reader(folder) as reader:
        topics = {c.topic: (c.msgtype, c.msgcount, c.msgdef.data) for c in reader.connections}
        for c in reader.connections:
            store.register(get_types_from_msg(c.msgdef.data, c.msgtype))
        assert reader.message_count == sum(count for _, count, _ in topics.values())
        messages = [(c.topic, t, bytes(raw), flatten(store.deserialize_cdr(raw, c.msgtype)))
                    for c, t, raw in reader.messages()]
    return topics, messages


def read_mcap(folder: Path) -> tuple[dict, list[tuple[str, int, bytes, dict]]]:
    """mcap + mcap-ros2-support: the same as read_rosbags, from the .mcap file alone."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    (path,) = folder.glob('*.mcap')
    with open(path, 'rb') as handle:
        reader = make_reader(handle, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == 'ros2'
        summary = reader.get_summary()
        counts = summary.statistics.channel_message_counts
        topics = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas[channel.schema_id]
            assert (schema.encoding, channel.message_encoding) == ('ros2msg', 'cdr')
            topics[channel.topic] = (schema.name, counts.get(cid, 0), schema.data.decode())
        messages = [(c.topic, m.log_time, m.data, flatten(decoded))
                    for _, c, m, decoded in reader.iter_decoded_messages(log_time_order=False)]
    return topics, messages


def check_bag_against_csvs(run_dir: Path, reader) -> None:
    """Every message of the reproducible bag: decoded it is its CSV row, its log time is its
    stamp; the counts of metadata.yaml / the summary are the messages in the file."""
    topics, messages = reader(run_dir / 'bag')
    assert set(topics) == {'/clock', '/parameter_changes', '/diagnostics', *DATA}   # no live change: empty
    assert topics['/parameter_changes'][:2] == ('rcl_interfaces/msg/ParameterEvent', 0)
    # a clean run's health: each node's final counts (clock, plant, controller), nothing while it ticks
    assert topics['/diagnostics'][:2] == ('diagnostic_msgs/msg/DiagnosticArray', 3)
    for topic, type_name in DATA.items():
        rows = read_csv(run_dir / (topic.lstrip('/').replace('/', '__') + '.csv'))
        mine = [m for m in messages if m[0] == topic]
        assert topics[topic][0] == type_name and topics[topic][1] == len(mine) == len(rows) == TICKS
        assert [m[3] for m in mine] == rows
        assert [m[1] for m in mine] == [int(r['header.stamp.sec']) * 10**9
                                        + int(r['header.stamp.nanosec']) for r in rows]
        assert topics[topic][2] == bag_mod.message_definition(type_name)
    clock = [m for m in messages if m[0] == '/clock']
    assert [m[1] for m in clock] == [k * 100_000_000 for k in range(TICKS)]   # each tick once
    assert len(messages) == sum(count for _, count, _ in topics.values())


def test_rosbags_reads_every_message_as_the_csv_rows(runs):
    check_bag_against_csvs(runs[0].run_dir, read_rosbags)


def test_mcap_reader_decodes_every_message_as_the_csv_rows(runs):
    check_bag_against_csvs(runs[0].run_dir, read_mcap)


def test_embedded_definitions_are_rosbag2_ros2msg(runs):
    """The .msg text of the type first, then each dependency after 80 '=' and 'MSG: pkg/msg/T'."""
    topics, _ = read_mcap(runs[0].run_dir / 'bag')
    definition = topics['/demo/attitude_state'][2]
    own = bag_mod.msg_file('gnc_msgs/msg/AttitudeState').read_text().rstrip('\n')
    assert definition.startswith(own + '\n' + '=' * 80 + '\nMSG: ')
    for dep in ('std_msgs/msg/Header', 'builtin_interfaces/msg/Time',
                'geometry_msgs/msg/Quaternion', 'geometry_msgs/msg/Vector3'):
        assert definition.count(f'\nMSG: {dep}\n') == 1, dep


def test_metadata_yaml_has_what_ros2_bag_info_reads(runs):
    run_dir = runs[0].run_dir
    info = yaml.safe_load((run_dir / 'bag' / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert info['version'] == 8 and info['storage_identifier'] == 'mcap'
    assert info['relative_file_paths'] == ['bag_0.mcap'] and (run_dir / 'bag' / 'bag_0.mcap').is_file()
    assert info['starting_time']['nanoseconds_since_epoch'] == 0
    assert info['duration']['nanoseconds'] == 5_000_000_000
    counts = {t['topic_metadata']['name']: t['message_count'] for t in info['topics_with_message_count']}
    assert info['message_count'] == sum(counts.values()) == info['files'][0]['message_count'] == 3 * TICKS + 3
    for topic in info['topics_with_message_count']:
        meta = topic['topic_metadata']
        assert meta['serialization_format'] == 'cdr'
        assert meta['type_description_hash'] == bag_mod.type_hash(meta['type']) != ''
        qos = yaml.safe_load(meta['offered_qos_profiles'])
        assert qos and qos[0]['reliability'] == 1, meta   # the publishers' offer: reliable
    bags = runs[0].results['bags']
    assert bags['bag']['path'] == 'bag' and bags['bag']['reproducible'] is True
    assert {t: v['messages'] for t, v in bags['bag']['topics'].items()} == counts


def test_wall_timing_topics_are_in_a_bag_of_their_own(runs):
    run_dir = runs[0].run_dir
    topics, messages = read_rosbags(run_dir / 'wall' / 'bag')
    assert {'/clock/ack', '/clock/status', '/rosout', '/parameter_events'} <= set(topics)
    assert not set(topics) & set(DATA)
    assert len(messages) == runs[0].results['bags']['wall']['messages']
    assert runs[0].results['bags']['wall']['reproducible'] is False


def test_two_runs_give_identical_message_data(runs):
    """Per topic the same messages (log time and CDR bytes) in the same order, and so the same
    sorted list of (topic, log time, bytes); the same metadata.yaml."""
    first, second = (read_mcap(r.run_dir / 'bag')[1] for r in runs)
    for topic in ('/clock', '/diagnostics', *DATA):
        assert [m[1:3] for m in first if m[0] == topic] == [m[1:3] for m in second if m[0] == topic]
    # the nodes' final /diagnostics share the last tick's log time and arrive in any order: the
    # recorder writes them in the order of their bytes (recorder.SEVERAL_PUBLISHERS)
    final = [m[1:3] for m in first if m[0] == '/diagnostics']
    assert len({log_ns for log_ns, _ in final}) == 1 and final == sorted(final)
    assert sorted(m[:3] for m in first) == sorted(m[:3] for m in second)
    # and the CSV in the same order as the bag: byte-identical from run to run
    csvs = [r.run_dir / 'diagnostics.csv' for r in runs]
    assert csvs[0].read_bytes() == csvs[1].read_bytes()
    from diagnostic_msgs.msg import DiagnosticArray
    from rclpy.serialization import deserialize_message
    rows = read_csv(csvs[0])
    bagged = [deserialize_message(m[2], DiagnosticArray) for m in first if m[0] == '/diagnostics']
    assert len(rows) == len(bagged) == 3
    assert [r['status.0.name'] for r in rows] == [m.status[0].name for m in bagged]
    assert [r['status.0.message'] for r in rows] == [m.status[0].message for m in bagged]
    assert (runs[0].run_dir / 'bag' / 'metadata.yaml').read_bytes() == \
        (runs[1].run_dir / 'bag' / 'metadata.yaml').read_bytes()


def test_bag_recorded_narrows_to_the_record_list(tmp_path):
    record = ['/demo/attitude_state', {'topic': '/demo/dipole_command', 'wall': True}]
    result = run_scenario(scenario(tmp_path, 'narrow', record=record, bag='recorded'),
                          out=tmp_path / 'run', in_process=True, progress=False)
    assert result.ok, result.results.get('failure')
    main, _ = read_rosbags(result.run_dir / 'bag')
    wall, wall_messages = read_rosbags(result.run_dir / 'wall' / 'bag')
    # and the live parameter changes (none here), the one topic bagged beside the record list
    assert set(main) == {'/demo/attitude_state', '/parameter_changes'}
    assert set(wall) == {'/demo/dipole_command'} and main['/parameter_changes'][1] == 0
    assert main['/demo/attitude_state'][1] == TICKS == wall['/demo/dipole_command'][1]
    assert [m[3] for m in wall_messages] == read_csv(result.run_dir / 'wall' / 'demo__dipole_command.csv')


def test_bag_none_writes_no_bag(tmp_path):
    result = run_scenario(scenario(tmp_path, 'nobag', bag='none'), out=tmp_path / 'run',
                          in_process=True, progress=False)
    assert result.ok and result.results['bags'] == {}
    assert not (result.run_dir / 'bag').exists() and not (result.run_dir / 'wall').exists()
    assert len(read_csv(result.run_dir / 'demo__attitude_state.csv')) == TICKS


@pytest.mark.parametrize('value', ['everything', True, ['/demo/attitude_state']])
def test_a_bad_bag_key_is_refused_naming_it(tmp_path, value):
    with pytest.raises(ScenarioError) as caught:
        load_scenario(scenario(tmp_path, 'bad', bag=value))
    assert str(caught.value).startswith('scenario.bag: must be one of all, recorded, none')


def test_stamp_is_read_from_the_cdr_bytes():
    from rclpy.serialization import serialize_message
    from rosgraph_msgs.msg import Clock
    msg = Clock()
    msg.clock.sec, msg.clock.nanosec = 12, 345
    assert bag_mod.stamp_ns(serialize_message(msg)) == 12 * 10**9 + 345
    assert bag_mod.stamped('gnc_msgs/msg/AttitudeState') and bag_mod.stamped('rosgraph_msgs/msg/Clock')
    assert not bag_mod.stamped('std_msgs/msg/String')
