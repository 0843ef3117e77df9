"""A publisher that builds and sends its messages only while something subscribes.

For topics a node offers every tick that most graphs never read (the attitude plant's ideal field,
magnetometer and gyro): a publish costs ~50 us of the tick's work whether or not anyone listens.
``OnDemandPublisher.publish(t_ns, values)`` keeps the sample's values instead, while nothing
subscribes, the last ``qos.depth`` of them; when the first subscriber matches (the publisher's
matched event, or a subscription count seen at a publish) they are sent in order, then every
sample is sent as it comes. A subscriber thus receives what the transient-local history of an
always-publishing node would have delivered to it (the last ``depth`` samples, then all), so a
reader that joins late, a controller waiting for a stamp included, is not left waiting.
Whatever produces the values (e.g. seeded noise draws) runs every tick regardless: the caller
computes them, this class only decides when they go out.
"""

from __future__ import annotations

from collections import deque
from typing import Any, Callable


class OnDemandPublisher:
    """``node``'s publisher of ``msg_type`` on ``topic`` with ``qos`` (its ``depth`` bounds the
    kept samples); ``fill(msg, t_ns, values)`` writes one sample into the reused message ``msg``
    (fields not written keep what the caller set once, e.g. frame_id and covariances)."""

    def __init__(self, node, msg_type, topic: str, qos, fill: Callable[[Any, int, Any], None]):
        from rclpy.event_handler import PublisherEventCallbacks
        self.msg = msg_type()
        self.fill = fill
        self.live = False                       # a subscriber has matched: send every sample
        self.kept: deque = deque(maxlen=qos.depth)
        self.publisher = node.create_publisher(
            msg_type, topic, qos, event_callbacks=PublisherEventCallbacks(matched=self._on_matched))

    def publish(self, t_ns: int, values) -> None:
        """Send the sample stamped t_ns (or keep it while nothing subscribes)."""
        if not self.live and self.publisher.get_subscription_count() > 0:
            self._go_live()
        if self.live:
            self._send(t_ns, values)
        else:
            self.kept.append((t_ns, values))

    def _on_matched(self, status) -> None:
        if status.current_count > 0 and not self.live:
            self._go_live()

    def _go_live(self) -> None:
        self.live = True
        while self.kept:
            self._send(*self.kept.popleft())

    def _send(self, t_ns: int, values) -> None:
        self.fill(self.msg, t_ns, values)
        self.publisher.publish(self.msg)
