"""The recorder's CSV rows read back with their field types (msgconv.row_reader): the figures get
from the file exactly the rows that were written, so the recorder need keep none in memory (a long
run's memory stays flat: bench/soak.py). Real rosidl-generated messages; no ROS graph."""

from __future__ import annotations

import math

import pytest

from gnc_sim import msgconv
from gnc_sim.orchestrator.recorder import CsvSink


def _messages():
    from gnc_msgs.msg import DipoleCommand, GuidanceStatus, MissionPhase, OrbitState
    orbit = OrbitState(spacecraft='servicer')
    orbit.header.stamp.sec, orbit.header.stamp.nanosec, orbit.header.frame_id = 7403, 200_000_000, 'eci'
    orbit.position_eci_m.x, orbit.position_eci_m.y = 6_999_999.123456789, -1.0e-300
    orbit.velocity_eci_mps.z = 7546.052013456789
    command = DipoleCommand(saturated=[True, False, True])
    command.header.frame_id = 'body'
    command.dipole_body_am2.x, command.dipole_body_am2.y = -2.0, 0.1 + 0.2
    phase = MissionPhase(phase=2, name='rendezvous', reason='detumbled: |omega| < 0.001 rad/s, 1, 2.5',
                         sequence=1, body_rate_radps=math.nan)
    status = GuidanceStatus()
    status.header.frame_id = 'eci'
    return [orbit, orbit, command, phase, status]


@pytest.mark.parametrize('index', range(5))
def test_a_row_read_back_from_the_csv_is_the_row_written(tmp_path, index):
    msg = _messages()[index]
    flatten = msgconv.flattener(type(msg))
    sink = CsvSink(tmp_path / 'topic.csv')
    written = [flatten(msg), flatten(msg)]
    for row in written:
        sink.write(row)
    read = sink.read_back(type(msg))
    sink.close()
    assert len(read) == 2 and sink.rows == 2
    for before, after in zip(written, read):
        assert list(before) == list(after)
        for key, value in before.items():
            if isinstance(value, float) and math.isnan(value):
                assert math.isnan(after[key]), key
            else:
                assert after[key] == value and type(after[key]) is type(value), (key, value, after[key])
