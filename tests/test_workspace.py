"""The workspace built by the set-up step: real rosidl messages, packages findable as ros2 run does."""

from __future__ import annotations

import math

import numpy as np

import pytest
from ament_index_python.packages import get_package_prefix

from gnc_sim import msgconv

PACKAGES = ['gnc_msgs', 'gnc_core', 'gnc_sim', 'gnc_ros2cli', 'orbit_plant', 'attitude_plant',
            'nmpc_guidance', 'detumble_ctrl']


@pytest.mark.parametrize('package', PACKAGES)
def test_package_is_in_the_ament_index(package):
    assert get_package_prefix(package).endswith(f'install/{package}')


def test_generated_messages_have_the_documented_fields():
    from gnc_msgs.msg import DipoleCommand, OrbitState, TickAck
    from gnc_msgs.srv import StepClock
    assert list(OrbitState.get_fields_and_field_types()) == [
        'header', 'spacecraft', 'position_eci_m', 'velocity_eci_mps', 'mass_kg']
    assert DipoleCommand.get_fields_and_field_types()['saturated'] == 'boolean[3]'
    assert TickAck.get_fields_and_field_types()['stamp'] == 'builtin_interfaces/Time'
    assert StepClock.Request.get_fields_and_field_types() == {'ticks': 'uint64'}


def test_flatten_and_yaml_round_the_same_fields():
    from gnc_msgs.msg import DipoleCommand
    msg = DipoleCommand()
    msg.header.stamp = msgconv.time_msg_from_ns(3_000_000_007)
    msg.header.frame_id = 'body'
    msg.dipole_body_am2.y = -2.0
    msg.saturated = [False, True, False]
    row = msgconv.flatten(msg)
    assert row['header.stamp.sec'] == 3 and row['header.stamp.nanosec'] == 7
    assert row['dipole_body_am2.y'] == -2.0 and row['saturated.1'] is True
    assert msgconv.stamp_ns(msg) == 3_000_000_007
    text = msgconv.to_yaml(msg)
    assert 'frame_id: body\n' in text and '  y: -2.0\n' in text and '- true\n' in text
    import yaml
    assert yaml.safe_load(text)['saturated'] == [False, True, False]


def test_compiled_flattener_gives_flattens_rows_exactly():
    """msgconv.flattener (the recorder's per-type compiled row) against the generic flatten on
    messages with every field set (numpy arrays, bools, strings, nested): the same columns in the
    same order, the same values and Python types; variable-length types fall back to flatten."""
    from gnc_msgs.msg import AttitudeState, ClockStatus, DipoleCommand, OrbitState
    from sensor_msgs.msg import Imu, MagneticField
    rng = np.random.default_rng(5)

    def filled(msg_type):
        msg = msg_type()
        for name, kind in msg_type.get_fields_and_field_types().items():
            value = getattr(msg, name)
            if msgconv.is_message(value):
                setattr(msg, name, filled(type(value)))
            elif kind == 'double':
                setattr(msg, name, float(rng.normal()))
            elif kind.startswith('double['):
                setattr(msg, name, rng.normal(size=len(value)))
            elif kind.startswith('boolean['):
                setattr(msg, name, [bool(b) for b in rng.integers(0, 2, len(value))])
            elif kind in ('int32', 'uint32'):
                setattr(msg, name, int(rng.integers(0, 1000)))
            elif kind == 'string':
                setattr(msg, name, 'body, "x"')
        return msg

    for msg_type in (AttitudeState, DipoleCommand, OrbitState, Imu, MagneticField):
        read = msgconv.flattener(msg_type)
        assert read is not msgconv.flatten
        for _ in range(5):
            msg = filled(msg_type)
            got, want = read(msg), msgconv.flatten(msg)
            assert list(got.items()) == list(want.items())
            assert [type(v) for v in got.values()] == [type(v) for v in want.values()]
    assert msgconv.flattener(ClockStatus) is msgconv.flatten      # sequence<string> waiting_for


def test_yaml_of_non_finite_floats_is_valid_yaml():
    from geometry_msgs.msg import Vector3
    import yaml
    back = yaml.safe_load(msgconv.to_yaml(Vector3(x=math.nan, y=math.inf, z=-math.inf)))
    assert math.isnan(back['x']) and back['y'] == math.inf and back['z'] == -math.inf
