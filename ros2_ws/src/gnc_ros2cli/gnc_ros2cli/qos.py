"""Subscription QoS of ``echo`` and ``hz``, chosen as ros2topic does.

Without QoS options the profile starts from ``sensor_data`` (best effort, volatile, depth 5) and
adapts to the publishers found in the graph: reliable when every publisher is reliable (so no
message is dropped), transient-local when every publisher is (so a latched status is seen).
Any ``--qos-*`` option switches the adaptation off and overrides the chosen preset.
"""

from __future__ import annotations

import argparse
import sys

from gnc_ros2cli.errors import EXIT_USAGE, CliError

PRESETS = ['system_default', 'sensor_data', 'services_default', 'parameters',
           'parameter_events', 'action_status_default', 'best_available']
HISTORY = ['system_default', 'keep_last', 'keep_all']
RELIABILITY = ['system_default', 'reliable', 'best_effort', 'best_available']
DURABILITY = ['system_default', 'transient_local', 'volatile', 'best_available']


def add_qos_arguments(parser: argparse.ArgumentParser, action: str = 'subscribe',
                      default_profile: str = 'sensor_data') -> None:
    """The ``--qos-*`` options; a publisher (``action='publish'``) does not adapt its policies."""
    adapted = ', default: determined from the publishers' if action == 'subscribe' else ''
    parser.add_argument('--qos-profile', choices=PRESETS, default=default_profile,
                        help=f'Quality of service preset profile to {action} with '
                             '(default: %(default)s)')
    parser.add_argument('--qos-depth', metavar='N', type=int, default=None,
                        help=f'Queue size setting to {action} with (overrides depth value of '
                             '--qos-profile option)')
    parser.add_argument('--qos-history', choices=HISTORY, default=None,
                        help=f'History of samples setting to {action} with (overrides history '
                             'value of --qos-profile option, default: keep_last)')
    parser.add_argument('--qos-reliability', choices=RELIABILITY, default=None,
                        help=f'Quality of service reliability setting to {action} with '
                             f'(overrides reliability value of --qos-profile option{adapted})')
    parser.add_argument('--qos-durability', choices=DURABILITY, default=None,
                        help=f'Quality of service durability setting to {action} with '
                             f'(overrides durability value of --qos-profile option{adapted})')


def explicit_qos(args: argparse.Namespace) -> bool:
    return any(getattr(args, key, None) is not None
               for key in ('qos_depth', 'qos_history', 'qos_reliability', 'qos_durability'))


def profile_from_args(args: argparse.Namespace):
    """The preset of ``--qos-profile`` with the ``--qos-*`` overrides applied."""
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSPresetProfiles,
                           QoSProfile, QoSReliabilityPolicy)
    preset = QoSPresetProfiles.get_from_short_key(getattr(args, 'qos_profile', 'sensor_data'))
    profile = QoSProfile(history=preset.history, depth=preset.depth,
                         reliability=preset.reliability, durability=preset.durability)
    if getattr(args, 'qos_history', None):
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if getattr(args, 'qos_depth', None) is not None:
        if args.qos_depth < 0:
            raise CliError(f'--qos-depth must be >= 0, got {args.qos_depth}', EXIT_USAGE)
        profile.depth = args.qos_depth
    if getattr(args, 'qos_reliability', None):
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if getattr(args, 'qos_durability', None):
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    return profile


def adapted_policies(publisher_profiles: list, profile) -> tuple:
    """(reliability, durability, notes): the policies that connect to every publisher."""
    from rclpy.qos import QoSDurabilityPolicy, QoSReliabilityPolicy
    notes = []
    if not publisher_profiles:
        return profile.reliability, profile.durability, notes
    reliable = sum(p.reliability == QoSReliabilityPolicy.RELIABLE for p in publisher_profiles)
    latched = sum(p.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL
                  for p in publisher_profiles)
    n = len(publisher_profiles)
    reliability = QoSReliabilityPolicy.RELIABLE if reliable == n else \
        QoSReliabilityPolicy.BEST_EFFORT
    durability = QoSDurabilityPolicy.TRANSIENT_LOCAL if latched == n else \
        QoSDurabilityPolicy.VOLATILE
    if 0 < reliable < n:
        notes.append('Some, but not all, publishers are offering QoSReliabilityPolicy.RELIABLE. '
                     'Falling back to QoSReliabilityPolicy.BEST_EFFORT as it will connect to '
                     'all publishers')
    if 0 < latched < n:
        notes.append('Some, but not all, publishers are offering '
                     'QoSDurabilityPolicy.TRANSIENT_LOCAL. Falling back to '
                     'QoSDurabilityPolicy.VOLATILE as it will connect to all publishers')
    return reliability, durability, notes


def choose_qos(node, topic: str, args: argparse.Namespace):
    """Subscription profile for ``topic``: explicit options, or adapted to its publishers."""
    profile = profile_from_args(args)
    if explicit_qos(args):
        return profile
    publishers = [info.qos_profile for info in node.get_publishers_info_by_topic(topic)]
    profile.reliability, profile.durability, notes = adapted_policies(publishers, profile)
    for note in notes:
        print(note, file=sys.stderr)
    return profile
