"""The Fast DDS profile of the GNC simulation: faster discovery, and a fast heartbeat on the
writers whose delivery a node waits for. No ROS here.

One text for both places it is used: ``tools/fastdds-discovery.xml`` (what env.sh exports as
``FASTRTPS_DEFAULT_PROFILES_FILE`` for shells, ``ros2 run`` and the CLI: the default scenarios'
topics; ``tests/test_fastdds_profile.py`` checks the file is :func:`profile_xml` of
:data:`DEFAULT_DELIVERED_TOPICS`) and ``<run>/fastdds.xml``, which the orchestrator writes with
the topics of the scenario it runs (a servicer named ``chaser`` has ``/chaser/impulse_command``),
unless the user has set a profile of their own.

Why each setting (docs/architecture.md, "ROS domains and discovery"):

- *Discovery.* Every participant announces itself every 0.5 s instead of every 3 s, so one whose
  first discovery exchange was lost (seen under load) is found within 0.5 s; and 20 initial
  announcements 100 ms apart instead of 5, which took an orchestrated start-up here from about
  4 s (in 3 runs of 5) to about 1 s. The lease stays at Fast DDS's default 20 s.
- *Delivered topics.* A reader acknowledges what it holds only when a heartbeat asks, so a
  ``wait_for_all_acked`` (``gnc_sim.lockstep.publish_delivered``: the mission manager's phase
  changes, guidance's impulse commands; each node's final ``/diagnostics``, gnc_sim.health) took
  ~2.9 s with the default 3 s heartbeat and takes ~10 ms with 10 ms on those writers and a zero
  heartbeat-response delay on every reader. rmw_fastrtps applies the data-writer profile named
  after a topic to its writers; a 10 ms heartbeat on *every* writer cost the mission ~20 % more
  CPU, hence the listed topics only.
"""

from __future__ import annotations

from typing import Iterable
from xml.sax.saxutils import quoteattr

# The writers every graph waits on (each node's final run-health counts, gnc_sim.health).
ALWAYS_DELIVERED = ('/diagnostics',)
# The topics of the workspace's default scenarios (tools/fastdds-discovery.xml): the mission
# manager's phase and guidance's commands to the spacecraft named 'servicer'.
DEFAULT_DELIVERED_TOPICS = ('/diagnostics', '/mission/phase', '/servicer/impulse_command')
HEARTBEAT_NS = 10_000_000       # the delivered topics' writers [ns] (Fast DDS default: 3 s)

_HEAD = """<?xml version="1.0" encoding="UTF-8"?>
<!-- The GNC simulation's Fast DDS profile, written by gnc_sim.fastdds_profile (its docstring says
     why each setting): announcements every 0.5 s and 20 at start-up 100 ms apart (faster,
     sturdier discovery on one host); a 10 ms heartbeat on the writers whose delivery a node waits
     for (wait_for_all_acked: ~10 ms instead of ~2.9 s), named by topic; every reader answers a
     heartbeat at once. Everything else keeps Fast DDS's defaults. -->
<profiles xmlns="http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles">
  <participant profile_name="gnc_default_participant" is_default_profile="true">
    <rtps>
      <builtin>
        <discovery_config>
          <leaseDuration><sec>20</sec></leaseDuration>
          <leaseAnnouncement><sec>0</sec><nanosec>500000000</nanosec></leaseAnnouncement>
          <initialAnnouncements>
            <count>20</count>
            <period><sec>0</sec><nanosec>100000000</nanosec></period>
          </initialAnnouncements>
        </discovery_config>
      </builtin>
    </rtps>
  </participant>
"""
_WRITER = """  <data_writer profile_name={name}>
    <times>
      <heartbeatPeriod><sec>{sec}</sec><nanosec>{nanosec}</nanosec></heartbeatPeriod>
    </times>
  </data_writer>
"""
_TAIL = """  <data_reader profile_name="gnc_default_reader" is_default_profile="true">
    <times>
      <heartbeatResponseDelay><sec>0</sec><nanosec>0</nanosec></heartbeatResponseDelay>
    </times>
  </data_reader>
</profiles>
"""


def profile_xml(delivered_topics: Iterable[str]) -> str:
    """The profile, with a fast-heartbeat data-writer profile for each topic (fully qualified ROS
    names, as rmw_fastrtps looks them up; ALWAYS_DELIVERED added), in sorted order."""
    topics = sorted(set(delivered_topics) | set(ALWAYS_DELIVERED))
    for topic in topics:
        if not topic.startswith('/'):
            raise ValueError(f'a delivered topic must be a fully qualified name, got {topic!r}')
    sec, nanosec = divmod(HEARTBEAT_NS, 1_000_000_000)
    return _HEAD + ''.join(_WRITER.format(name=quoteattr(t), sec=sec, nanosec=nanosec) for t in topics) + _TAIL
