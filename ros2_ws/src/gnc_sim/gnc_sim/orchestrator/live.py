"""The live view: a run's topics served over the Foxglove WebSocket protocol (``--foxglove``).

``LiveView`` starts a ``foxglove-sdk`` WebSocket server in the orchestrator's process. The
recorder hands it each recorded or bagged topic once (``forwarder``) and then every message's CDR
bytes as they arrive, with the bag's log time (sim time): each topic is a channel with message
encoding ``cdr`` and a ``ros2msg`` schema, the same text the bag embeds
(``bag.message_definition``), so the Foxglove app decodes the ROS 2 messages itself. Each tick
is broadcast as the server's time, and the ROS graph (which node publishes and subscribes to
which topic) goes to the app's Topic Graph panel.

Three derived topics help the mission layout (tools/foxglove/mission-layout.json), computed here
only while the live view is on (docs/foxglove.md): ``/live<topic>/rate`` (|omega| of every
AttitudeState topic), ``/live/relative`` (servicer-target distance and speed) and
``/live/orbit_scene`` (a foxglove.SceneUpdate of the Earth and the orbits, in kilometres).
"""

from __future__ import annotations

import math
import time
from typing import Any, Callable

from . import bag as bag_mod

DEFAULT_HOST = '127.0.0.1'
DEFAULT_PORT = 8765
SERVER_NAME = 'gnc_sim'
ATTITUDE_TYPE = 'gnc_msgs/msg/AttitudeState'
ORBIT_TYPE = 'gnc_msgs/msg/OrbitState'
RELATIVE_TOPIC = '/live/relative'
SCENE_TOPIC = '/live/orbit_scene'
SCENE_FRAME = 'eci_km'          # the scene's frame: ECI axes, kilometres
SCENE_PERIOD_S = 0.1            # at most this often a scene update [s, wall]: the app need not redraw faster
TRAIL_STEP_NS = 30_000_000_000  # a trail point every 30 s of sim time (800 for the 24,000 s mission)
EARTH_RADIUS_KM = 6378.137
MARKER_KM = 150.0               # diameter of a spacecraft's sphere: visible at orbit scale
COLOURS = {'servicer': (0.2, 0.6, 1.0), 'target': (1.0, 0.5, 0.1)}
RATE_SCHEMA = {'type': 'object', 'title': 'gnc_sim.live.AttitudeRate',
               'properties': {'omega_norm_radps': {'type': 'number'},
                              'stamp_s': {'type': 'number'}}}
RELATIVE_SCHEMA = {'type': 'object', 'title': 'gnc_sim.live.Relative',
                   'properties': {'distance_m': {'type': 'number'},
                                  'relative_speed_mps': {'type': 'number'},
                                  'stamp_s': {'type': 'number'}}}


class LiveViewError(Exception):
    """The live view could not start (port in use, bad host): nothing of the run has started."""


def rate_topic(topic: str) -> str:
    """The derived |omega| topic of an AttitudeState topic: /attitude/state -> /live/attitude/state/rate."""
    return f'/live{topic}/rate'


class LiveView:
    """The WebSocket server and its channels; ``close`` stops it."""

    def __init__(self, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT) -> None:
        import foxglove
        from foxglove.websocket import Capability
        self.host = host
        # A context of its own: the channels of this run and no others (not the SDK's global one).
        self.context = foxglove.Context()
        try:
            self.server = foxglove.start_server(name=SERVER_NAME, host=host, port=port,
                                                capabilities=[Capability.Time,
                                                              Capability.ConnectionGraph],
                                                context=self.context)
        except Exception as exc:  # noqa: BLE001 - the SDK raises its own error types for a bind failure
            raise LiveViewError(f'--foxglove: cannot serve on {host}:{port}: {exc}') from exc
        self.port = self.server.port
        self.channels: dict[str, Any] = {}
        self.orbits = _OrbitDerived(self.context)

    @property
    def url(self) -> str:
        host = f'[{self.host}]' if ':' in self.host else self.host
        return f'ws://{host}:{self.port}'

    def banner(self) -> str:
        """What the run prints at its start: the URL and how to open it."""
        text = (f'foxglove: live view on {self.url} (Foxglove app: Open connection > Foxglove '
                f'WebSocket > {self.url}; mission layout: Layouts > Import from file > '
                'tools/foxglove/mission-layout.json)')
        web = self.server.app_url()      # the SDK's link that opens this server in the web app
        return f'{text}\nfoxglove: or in a browser: {web}' if web else text

    def forwarder(self, topic: str, type_name: str) -> Callable[[int, bytes], None]:
        """Advertise ``topic`` and return what forwards one message: (log time [ns], CDR bytes)."""
        import foxglove
        schema = foxglove.Schema(name=type_name, encoding='ros2msg',
                                 data=bag_mod.message_definition(type_name).encode())
        channel = foxglove.Channel(topic, schema=schema, message_encoding='cdr',
                                   context=self.context)
        self.channels[topic] = channel
        log = channel.log
        derive = self._derivation(topic, type_name)
        if derive is None:
            return lambda log_ns, data: log(data, log_time=log_ns)

        def forward(log_ns: int, data: bytes) -> None:
            log(data, log_time=log_ns)
            derive(log_ns, data)
        return forward

    def _derivation(self, topic: str, type_name: str) -> Callable[[int, bytes], None] | None:
        if type_name == ATTITUDE_TYPE:
            return _rate_derivation(self.context, topic)
        if type_name == ORBIT_TYPE:
            return self.orbits.on_message
        return None

    def publish_graph(self, edges: dict[str, tuple[list[str], list[str]]]) -> None:
        """The ROS graph for the app's Topic Graph panel: topic -> (publishing nodes,
        subscribing nodes). The server sends clients only what changed since the last one."""
        import foxglove
        graph = foxglove.ConnectionGraph()
        for topic, (publishers, subscribers) in sorted(edges.items()):
            if publishers:
                graph.set_published_topic(topic, publishers)
            if subscribers:
                graph.set_subscribed_topic(topic, subscribers)
        self.server.publish_connection_graph(graph)

    def tick(self, t_ns: int) -> None:
        """The sim time of a tick, as the server's time (the app's clock follows it)."""
        self.server.broadcast_time(t_ns)

    def close(self) -> None:
        """Stop the server (clients see the connection close) and close the channels."""
        self.server.stop()
        for channel in self.channels.values():
            channel.close()
        self.orbits.close()


def _rate_derivation(context, topic: str) -> Callable[[int, bytes], None]:
    """|omega| [rad/s] of each message of an AttitudeState topic, on a JSON channel."""
    import foxglove
    from rclpy.serialization import deserialize_message
    from gnc_sim.msgconv import import_message_type
    msg_type = import_message_type(ATTITUDE_TYPE)
    channel = foxglove.Channel(rate_topic(topic), schema=RATE_SCHEMA, context=context)

    def derive(log_ns: int, data: bytes) -> None:
        w = deserialize_message(data, msg_type).angular_velocity_body_radps
        channel.log({'omega_norm_radps': math.sqrt(w.x * w.x + w.y * w.y + w.z * w.z),
                     'stamp_s': log_ns / 1e9}, log_time=log_ns)
    return derive


class _OrbitDerived:
    """From the OrbitState topics: the servicer-target distance, and the 3-D scene of the orbits."""

    def __init__(self, context) -> None:
        from gnc_sim.msgconv import import_message_type
        self.context = context
        self.msg_type = import_message_type(ORBIT_TYPE)
        self.latest: dict[str, tuple[int, tuple, tuple]] = {}   # spacecraft -> (ns, r [m], v [m/s])
        self.trails: dict[str, list[tuple[float, float, float]]] = {}
        self.trail_ns: dict[str, int] = {}
        self.next_scene = 0.0
        self._relative = self._scene = None

    def on_message(self, log_ns: int, data: bytes) -> None:
        from rclpy.serialization import deserialize_message
        msg = deserialize_message(data, self.msg_type)
        r, v = msg.position_eci_m, msg.velocity_eci_mps
        self.latest[msg.spacecraft] = (log_ns, (r.x, r.y, r.z), (v.x, v.y, v.z))
        self._trail(msg.spacecraft, log_ns, (r.x / 1e3, r.y / 1e3, r.z / 1e3))
        self._publish_relative(log_ns)
        now = time.monotonic()
        if now >= self.next_scene:
            self.next_scene = now + SCENE_PERIOD_S
            self._publish_scene(log_ns)

    def _trail(self, name: str, log_ns: int, point_km: tuple) -> None:
        if log_ns >= self.trail_ns.get(name, -TRAIL_STEP_NS) + TRAIL_STEP_NS:
            self.trails.setdefault(name, []).append(point_km)
            self.trail_ns[name] = log_ns

    def _publish_relative(self, log_ns: int) -> None:
        """Once both states of one stamp are in (the orbit plant publishes them together)."""
        servicer, target = self.latest.get('servicer'), self.latest.get('target')
        if servicer is None or target is None or servicer[0] != target[0]:
            return
        if self._relative is None:
            import foxglove
            self._relative = foxglove.Channel(RELATIVE_TOPIC, schema=RELATIVE_SCHEMA,
                                              context=self.context)
        self._relative.log({'distance_m': math.dist(servicer[1], target[1]),
                            'relative_speed_mps': math.dist(servicer[2], target[2]),
                            'stamp_s': log_ns / 1e9}, log_time=log_ns)

    def _publish_scene(self, log_ns: int) -> None:
        from foxglove.channels import SceneUpdateChannel
        from foxglove.messages import SceneUpdate
        if self._scene is None:
            self._scene = SceneUpdateChannel(SCENE_TOPIC, context=self.context)
        entities = [_earth(log_ns)] + [_spacecraft(name, log_ns, state[1], self.trails[name])
                                       for name, state in sorted(self.latest.items())]
        self._scene.log(SceneUpdate(entities=entities), log_time=log_ns)

    def close(self) -> None:
        for channel in (self._relative, self._scene):
            if channel is not None:
                channel.close()


def _timestamp(log_ns: int):
    from foxglove.messages import Timestamp
    return Timestamp(sec=log_ns // 1_000_000_000, nsec=log_ns % 1_000_000_000)


def _pose(x: float = 0.0, y: float = 0.0, z: float = 0.0):
    from foxglove.messages import Pose, Quaternion, Vector3
    return Pose(position=Vector3(x=x, y=y, z=z), orientation=Quaternion(w=1.0))


def _earth(log_ns: int):
    from foxglove.messages import Color, SceneEntity, SpherePrimitive, Vector3
    d = 2 * EARTH_RADIUS_KM
    return SceneEntity(timestamp=_timestamp(log_ns), frame_id=SCENE_FRAME, id='earth',
                       spheres=[SpherePrimitive(pose=_pose(), size=Vector3(x=d, y=d, z=d),
                                                color=Color(r=0.1, g=0.3, b=0.6, a=0.6))])


def _spacecraft(name: str, log_ns: int, r_m: tuple, trail_km: list):
    """A sphere where the spacecraft is and a line through its trail."""
    from foxglove.messages import (Color, LinePrimitive, Point3, SceneEntity, SpherePrimitive,
                                   Vector3)
    red, green, blue = COLOURS.get(name, (0.8, 0.8, 0.8))
    colour = Color(r=red, g=green, b=blue, a=1.0)
    x, y, z = (c / 1e3 for c in r_m)
    points = [Point3(x=p[0], y=p[1], z=p[2]) for p in trail_km] + [Point3(x=x, y=y, z=z)]
    return SceneEntity(
        timestamp=_timestamp(log_ns), frame_id=SCENE_FRAME, id=name,
        spheres=[SpherePrimitive(pose=_pose(x, y, z),
                                 size=Vector3(x=MARKER_KM, y=MARKER_KM, z=MARKER_KM),
                                 color=colour)],
        lines=[LinePrimitive(pose=_pose(), thickness=2.0, scale_invariant=True, points=points,
                             color=colour)])
