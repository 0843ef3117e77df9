"""Command authority: a command topic takes commands only from the node the graph names.

Who sent a message is the publisher's gid (``rmw_message_info_t.publisher_gid``) checked against
the graph (``node.get_publishers_info_by_topic``: node name and endpoint gid of every publisher).
rclpy 7.1 (Jazzy) does not hand that gid to Python: its ``MessageInfo`` holds only the two
timestamps and the sequence numbers, and its EventsExecutor fails (``SystemError``) on a callback
that asks for message info at all. So :class:`AuthorizedSubscription` keeps, next to the ordinary
subscription (which wakes the node), a second reader of the same topic that only it takes from,
with ``rcl_take_serialized_message`` through ctypes (the same librcl rclpy uses), which fills in
the full message info. Each message is then delivered once, from that reader, with its sender's
verdict; the ordinary subscription is raw (its serialized copy, never deserialized, is only the
wake-up and the count that the second reader must have caught up with: both readers are in the
same participant and receive the same samples), so a message is deserialized once.

The sender's node name is cached per gid, so the graph is looked up once per new publisher, not
per message; an unknown gid refreshes it (a publisher whose node name has not reached this node's graph yet is
waited for, up to ``LOOKUP_TIMEOUT_S`` of wall time, which changes no number of the run).

The commander is a declared parameter of the receiving node (``command_sender``,
``status_sender``, ``phase_sender``), defaulting to the node name the scenarios use
(``detumble_ctrl``, ``guidance``, ``mission_manager``); ``'*'`` takes any sender (commands by hand
with ``ros2 topic pub``, whose node has a generated name) and costs nothing (a plain
subscription). A name may carry its namespace (``/ns/name``) or not (then any namespace matches).
Where the expected sender varies per message, ``allowed`` is a function of the message: the sim
clock takes an acknowledgement (``/clock/ack``) or a parked note (``/clock/parked``) only from the
node of the participant it names (``gnc_sim.clock.node``). docs/trust.md.
"""

from __future__ import annotations

import ctypes
import re
import time
from typing import Any, Callable

ANY_SENDER = '*'
LOOKUP_TIMEOUT_S = 2.0        # longest wait for an unknown publisher to show in the graph [s, wall]
LOOKUP_POLL_S = 0.01
CATCH_UP_TIMEOUT_S = 1.0      # longest wait for the second reader to have a woken message [s, wall]
UNKNOWN_NODE = '_NODE_NAME_UNKNOWN_'   # what rmw reports before the node's name is discovered
UNATTRIBUTED = 'unattributed'
_NAME = re.compile(r'^(/([A-Za-z_][A-Za-z0-9_]*/)*)?[A-Za-z_][A-Za-z0-9_]*$')
RCL_RET_OK = 0


def check_commander(parameter: str, value: Any) -> str:
    """The commander parameter: a node name (``name`` or ``/ns/name``) or ``'*'``."""
    from gnc_sim.lockstep import ParameterError
    if value == ANY_SENDER:
        return value
    if not isinstance(value, str) or not _NAME.match(value):
        raise ParameterError(parameter, "must be a node name (letters, digits, _; optionally "
                             f"/namespace/name) or '*' (any sender), got {value!r}")
    return value


def declare_commander(node, parameter: str, default: str, topic: str) -> str:
    """Declare and validate a commander parameter (read-only, described)."""
    from gnc_sim import lockstep
    return check_commander(parameter, lockstep.declare(
        node, parameter, default,
        f"Command authority: the only node whose messages on {topic} are taken (its node name, "
        f"or /namespace/name); '*' takes any sender (e.g. ros2 topic pub by hand)"))


def gid_text(gid: bytes) -> str:
    return '.'.join(format(x, '02x') for x in gid)


# -- rcl through ctypes: a take that keeps the publisher's gid -----------------------------------

class _Allocator(ctypes.Structure):
    _fields_ = [('allocate', ctypes.c_void_p), ('deallocate', ctypes.c_void_p),
                ('reallocate', ctypes.c_void_p), ('zero_allocate', ctypes.c_void_p),
                ('state', ctypes.c_void_p)]


class _Uint8Array(ctypes.Structure):        # rcutils_uint8_array_t = rcl_serialized_message_t
    _fields_ = [('buffer', ctypes.POINTER(ctypes.c_uint8)), ('buffer_length', ctypes.c_size_t),
                ('buffer_capacity', ctypes.c_size_t), ('allocator', _Allocator)]


class _Gid(ctypes.Structure):               # rmw_gid_t (Jazzy: 16 bytes)
    _fields_ = [('implementation_identifier', ctypes.c_char_p), ('data', ctypes.c_uint8 * 16)]


class _MessageInfo(ctypes.Structure):       # rmw_message_info_t (Jazzy)
    _fields_ = [('source_timestamp', ctypes.c_int64), ('received_timestamp', ctypes.c_int64),
                ('publication_sequence_number', ctypes.c_uint64),
                ('reception_sequence_number', ctypes.c_uint64), ('publisher_gid', _Gid),
                ('from_intra_process', ctypes.c_bool)]


_LIBS: dict[str, Any] = {}


def _libs():
    if not _LIBS:
        rcl, rcutils = ctypes.CDLL('librcl.so'), ctypes.CDLL('librcutils.so')
        rcutils.rcutils_get_default_allocator.restype = _Allocator
        rcutils.rcutils_uint8_array_init.argtypes = [ctypes.POINTER(_Uint8Array), ctypes.c_size_t,
                                                     ctypes.POINTER(_Allocator)]
        rcutils.rcutils_uint8_array_fini.argtypes = [ctypes.POINTER(_Uint8Array)]
        rcl.rcl_take_serialized_message.argtypes = [ctypes.c_void_p, ctypes.POINTER(_Uint8Array),
                                                    ctypes.POINTER(_MessageInfo), ctypes.c_void_p]
        _LIBS.update(rcl=rcl, rcutils=rcutils)
    return _LIBS


class _GidReader:
    """A private rcl subscription of ``topic`` (no executor takes from it): ``take()`` ->
    (serialized bytes, publisher gid) or None when it holds nothing."""

    def __init__(self, node, msg_type, topic: str, qos) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.type_support import check_is_valid_msg_type
        check_is_valid_msg_type(msg_type)
        with node.handle:
            self.handle = _rclpy.Subscription(node.handle, msg_type, topic, qos.get_c_qos_profile())
        libs = _libs()
        self._take = libs['rcl'].rcl_take_serialized_message
        self._allocator = libs['rcutils'].rcutils_get_default_allocator()
        self._buffer = _Uint8Array()
        if libs['rcutils'].rcutils_uint8_array_init(ctypes.byref(self._buffer), 0,
                                                    ctypes.byref(self._allocator)) != RCL_RET_OK:
            raise RuntimeError(f'cannot allocate the take buffer of {topic}')
        self._info = _MessageInfo()
        # the take's arguments, made once (the handle lives until ``destroy``: this object holds
        # it, and nothing else destroys it)
        self._pointer = self.handle.pointer
        self._args = (ctypes.byref(self._buffer), ctypes.byref(self._info), None)
        self._gid_address = ctypes.addressof(self._info.publisher_gid.data)

    def take(self) -> tuple[bytes, bytes] | None:
        if self._pointer is None or self._take(self._pointer, *self._args) != RCL_RET_OK:
            return None
        return (ctypes.string_at(self._buffer.buffer, self._buffer.buffer_length),
                ctypes.string_at(self._gid_address, 16))

    def destroy(self) -> None:
        self._pointer = None
        self.handle.destroy_when_not_in_use()


def matches(sender: str, allowed: str) -> bool:
    """Is node ``sender`` (``name`` or ``/ns/name``) the one ``allowed`` names? A name without a
    namespace matches it in any namespace."""
    if allowed.startswith('/'):
        return (sender if sender.startswith('/') else '/' + sender) == allowed
    return sender.rsplit('/', 1)[-1] == allowed


_READERS: list = []     # (node, _GidReader) of this process, destroyed by ``release``


def release(node=None) -> None:
    """Destroy the private readers of ``node`` (all with None): rclpy does not know them, so
    ``destroy_node`` does not (``lockstep.run_node`` and the in-process host call this)."""
    keep = []
    for owner, reader in _READERS:
        if node is None or owner is node:
            reader.destroy()
        else:
            keep.append((owner, reader))
    _READERS[:] = keep


class AuthorizedSubscription:
    """A subscription of ``topic`` whose callback gets ``(msg, accepted, sender)``: accepted is
    True for a message of the commander ``allowed`` (always with ``'*'``), sender the publisher's
    node name (``'unattributed'`` if the graph never named it; then not accepted).

    ``allowed`` is a node name, ``'*'``, or, where the expected sender varies per message, a
    function ``allowed(msg) -> name or '*'`` (the sim clock's acknowledgements: each names the
    participant it is from, and only that participant's node may send it).

    Per message: the ordinary subscription is raw (the executor hands over the serialized
    bytes, nothing is deserialized for the wake-up); the second reader's take gives the same
    bytes and the gid; the message is deserialized once, from those. The gid's node name is
    cached (the graph is looked up once per publisher); the match against the expected name is
    a string comparison per message.
    """

    def __init__(self, node, msg_type, topic: str, qos, allowed: 'str | Callable[[Any], str]',
                 callback: Callable[[Any, bool, str], None]) -> None:
        self.node = node
        self.topic = topic
        self.allowed = allowed
        self.msg_type = msg_type
        self.callback = callback
        self._expected = allowed if callable(allowed) else None
        self._names: dict[bytes, str] = {}     # publisher gid -> its node name (from the graph)
        self.lookups = 0
        self.woken = 0         # messages the ordinary subscription delivered
        self.taken = 0         # messages taken from the gid reader
        if allowed == ANY_SENDER:
            self._reader = None
            node.create_subscription(msg_type, topic, lambda msg: callback(msg, True, ''), qos)
            return
        from rclpy.serialization import deserialize_message
        self._deserialize = deserialize_message
        self._reader = _GidReader(node, msg_type, topic, qos)
        _READERS.append((node, self._reader))
        node.create_subscription(msg_type, topic, self._on_wake, qos, raw=True)

    def _handle(self, data: bytes, gid: bytes) -> None:
        msg = self._deserialize(data, self.msg_type)
        accepted, sender = self.verdict(gid, msg)
        self.callback(msg, accepted, sender)

    def describe(self) -> str:
        if callable(self.allowed):
            return f'{self.topic} <- the node each message names'
        return f'{self.topic} <- {"any sender" if self.allowed == ANY_SENDER else self.allowed}'

    def _on_wake(self, data: bytes) -> None:
        self.woken += 1
        deadline = None
        while True:      # everything the reader has (it may have a sample the wake-up never saw)
            taken = self._reader.take()
            if taken is None:
                if self.taken >= self.woken:
                    return
                deadline = deadline or time.monotonic() + CATCH_UP_TIMEOUT_S
                if time.monotonic() > deadline:
                    self.taken = self.woken      # give up on this one: never guess its sender
                    self.callback(self._deserialize(data, self.msg_type), False, UNATTRIBUTED)
                    return
                time.sleep(0.0001)
                continue
            self.taken += 1
            self._handle(*taken)

    def expected(self, msg=None) -> str:
        """The node name (or ``'*'``) that may send ``msg``."""
        return self._expected(msg) if self._expected is not None else self.allowed

    def verdict(self, gid: bytes, msg=None) -> tuple[bool, str]:
        """(accepted, sender's node name) of a message ``msg`` from publisher ``gid``."""
        expected = self.expected(msg)
        if expected == ANY_SENDER:
            return True, self._names.get(gid, '')
        name = self._names.get(gid)
        if name is None:
            name = self._lookup(gid)
            if name is None:     # not cached: the graph may know it next time
                return False, f'{UNATTRIBUTED} (gid {gid_text(gid)})'
            self._names[gid] = name
        return matches(name, expected), name

    def _find(self, gid: bytes) -> str | None:
        self.lookups += 1
        for endpoint in self.node.get_publishers_info_by_topic(self.topic):
            if bytes(int(x) for x in endpoint.endpoint_gid)[:len(gid)] == gid \
                    and endpoint.node_name and endpoint.node_name != UNKNOWN_NODE:
                namespace = endpoint.node_namespace.rstrip('/')
                return f'{namespace}/{endpoint.node_name}' if namespace else endpoint.node_name
        return None

    def _lookup(self, gid: bytes) -> str | None:
        deadline = time.monotonic() + LOOKUP_TIMEOUT_S
        while True:
            found = self._find(gid)
            if found is not None or time.monotonic() >= deadline:
                return found
            time.sleep(LOOKUP_POLL_S)
