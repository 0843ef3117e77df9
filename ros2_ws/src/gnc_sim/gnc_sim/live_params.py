"""Live parameters: ``ros2 param set`` on a running node, applied at a tick boundary, recorded.

A node lists the parameters that may change while it runs in its class attribute
``LIVE_PARAMETERS`` (gains, limits, thresholds; every other parameter is structural and refused
by ``gnc_sim.lockstep.declare``'s guard: "structural: set it in the scenario and restart"), and
builds one ``LiveParameters`` after its own parameters::

    self.live = LiveParameters(self, controller_config, self._apply_config)
    ...
    self.live.at(t_ns)   # first thing wherever the node works on data stamped t_ns

``ros2 param set NODE NAME VALUE`` of a live parameter runs the node's own config function (the
one it validated its parameters with at start-up) on its parameters with the new value: a bad
value is refused with that function's message and the node keeps the old one. An accepted value
waits: it is applied from the first stamp after the newest the node has worked on (with the
clock paused between ticks k and k+1, from tick k+1), by calling ``apply(config, changes, t_ns)``
with the new config; the change is logged (old -> new, the sim time) and published on
``/parameter_changes`` (rcl_interfaces/ParameterEvent, stamped with the sim time it applies
from, transient-local; in the run's bag).

For a rerun the node's ``parameter_schedule`` parameter lists timed changes
(``gnc_sim.param_schedule``: ``'AT_S NAME VALUE'``), validated at start-up and applied the same
way at the first stamp >= AT_S; ``python -m gnc_sim.live_params RUN`` prints the schedule of a
run's recorded changes, so that the rerun gives the live run's numbers.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from gnc_sim import lockstep
from gnc_sim.offline_params import OfflineParameters
from gnc_sim.param_schedule import (CHANGES_TOPIC, SCHEDULE_PARAMETER, Change, ScheduleError,
                                    entries, parse_schedule, value_text)


@dataclass
class _Batch:
    """Changes accepted together: applied at the first stamp > after_ns (a live set) or
    >= at_ns (a scheduled one)."""

    values: dict[str, Any]
    after_ns: int | None = None
    at_ns: int | None = None
    source: str = 'ros2 param set'

    def due(self, t_ns: int) -> bool:
        if self.at_ns is not None:
            return t_ns >= self.at_ns
        return self.after_ns is None or t_ns > self.after_ns


def plain(value: Any) -> Any:
    """An rclpy parameter value as the config functions read it (arrays as lists)."""
    if isinstance(value, tuple) or type(value).__name__ == 'array':
        return list(value)
    return value


def declare_schedule(node) -> list:
    """Declare ``parameter_schedule`` on a node with live parameters (or read it from
    ``OfflineParameters``: the node's ``declare_parameters`` calls this, so ``check`` knows it)."""
    return lockstep.declare(
        node, SCHEDULE_PARAMETER, [''],
        "Timed changes of live parameters for a rerun: strings 'AT_S NAME VALUE' (sim time "
        '[s] from which it applies, the parameter, its value as YAML); python -m '
        'gnc_sim.live_params RUN prints those of a run')


class LiveParameters:
    """The live parameters of one node (see the module's doc).

    :param node: the node; its class's ``LIVE_PARAMETERS`` names the live ones.
    :param config: the node's config function (declares on a Node, or reads from
        ``OfflineParameters``), raising ``lockstep.ParameterError`` on a bad value.
    :param apply: ``apply(config, changes, t_ns)``: make the node use ``config`` from the stamp
        ``t_ns`` on (``changes``: {name: new value}).
    """

    def __init__(self, node, config: Callable[[Any], Any],
                 apply: Callable[[Any, dict[str, Any], int], None]) -> None:
        from rcl_interfaces.msg import ParameterEvent
        self.node = node
        self.live = frozenset(getattr(node, 'LIVE_PARAMETERS', ()))
        self.config = config
        self.apply = apply
        self.node_name = node.get_fully_qualified_name()
        self.now_ns: int | None = None              # newest stamp the node has worked on
        self.queue: list[_Batch] = []
        self.applied: list[Change] = []
        self.refused = 0
        self._setting = False                         # True while applying a scheduled change
        self.effective = {n: plain(node.get_parameter(n).value) for n in self.live
                          if node.has_parameter(n)}
        unknown = sorted(self.live - set(self.effective))
        if unknown:
            raise RuntimeError(f'LIVE_PARAMETERS names undeclared parameters {unknown}')
        self._schedule(declare_schedule(node))
        self._publisher = node.create_publisher(ParameterEvent, CHANGES_TOPIC,
                                                lockstep.DATA_QOS)
        node.add_on_set_parameters_callback(self._on_set)

    # -- start-up ------------------------------------------------------------------------

    def _schedule(self, schedule: list) -> None:
        """Validate ``parameter_schedule`` (each change on the values before it) and queue it."""
        try:
            changes = parse_schedule([e for e in schedule if e != ''])
        except ScheduleError as exc:
            raise lockstep.ParameterError(SCHEDULE_PARAMETER, str(exc).split(': ', 1)[1]) \
                from None
        values = self._values()
        for i, change in enumerate(changes):
            if change.name not in self.live:
                raise lockstep.ParameterError(
                    SCHEDULE_PARAMETER, f"change {i} ({change.entry()!r}): '{change.name}' is "
                    + ('not a parameter of this node' if not self.node.has_parameter(change.name)
                       else f'{lockstep.STRUCTURAL}; live ones: {", ".join(sorted(self.live))}'))
            values[change.name] = change.value
            problem = self._problem(values)
            if problem:
                raise lockstep.ParameterError(
                    SCHEDULE_PARAMETER, f'change {i} ({change.entry()!r}): {problem}')
            self.queue.append(_Batch({change.name: change.value}, at_ns=change.at_ns,
                                     source=f'{SCHEDULE_PARAMETER}[{i}]'))

    def _values(self) -> dict[str, Any]:
        """Every parameter of the node now (accepted values, applied or not)."""
        return {name: plain(p.value) for name, p in self.node._parameters.items()}

    def _problem(self, values: dict[str, Any]) -> str | None:
        """The config function's message for ``values``, None if they are valid."""
        try:
            self.config(OfflineParameters(values))
        except ValueError as exc:
            return str(exc)
        return None

    # -- ros2 param set --------------------------------------------------------------------

    def _on_set(self, parameters):
        """rclpy's on-set callback: validate live values as at start-up and queue them."""
        from rcl_interfaces.msg import SetParametersResult
        if self._setting:
            return SetParametersResult(successful=True)
        names = [p.name for p in parameters if self.node.has_parameter(p.name)]
        if not names or any(n not in self.live for n in names):
            return SetParametersResult(successful=True)   # declarations; structural: the guard
        values = self._values()
        changes = {p.name: plain(p.value) for p in parameters}
        values.update(changes)
        problem = self._problem(values)
        text = ', '.join(f'{n} = {value_text(v)}' for n, v in changes.items())
        if problem:
            self.refused += 1
            self.node.get_logger().error(
                f'refused setting {text}: {problem}; keeping '
                + ', '.join(f'{n} = {value_text(self.effective[n])}' for n in changes)
                + f' [refused parameter sets: {self.refused} so far]')
            return SetParametersResult(successful=False, reason=problem)
        after = self.now_ns
        self.queue.append(_Batch(changes, after_ns=after))
        when = 'the first tick' if after is None else \
            f'the tick after t={lockstep.format_time(after)} s'
        self.node.get_logger().info(f'accepted {text}: applied from {when}')
        return SetParametersResult(successful=True)

    # -- at each tick ----------------------------------------------------------------------

    def at(self, t_ns: int) -> None:
        """The node works on stamp ``t_ns`` now: apply every change due (call this first)."""
        if self.now_ns is None or t_ns > self.now_ns:
            self.now_ns = t_ns
        if self.queue and self.queue[0].due(t_ns):
            self._apply_due(t_ns)

    def _apply_due(self, t_ns: int) -> None:
        due = []
        while self.queue and self.queue[0].due(t_ns):
            due.append(self.queue.pop(0))
        changes: dict[str, Any] = {}
        for batch in due:
            changes.update(batch.values)
        scheduled = {n: v for b in due if b.at_ns is not None for n, v in b.values.items()}
        if scheduled:                       # a rerun: the node's parameters take the values too
            from rclpy.parameter import Parameter
            self._setting = True
            try:
                self.node.set_parameters([Parameter(n, value=v) for n, v in scheduled.items()])
            finally:
                self._setting = False
        values = self._values()
        values.update(changes)
        config = self.config(OfflineParameters(values))
        old = {n: self.effective[n] for n in changes}
        self.apply(config, changes, t_ns)
        self.effective.update(changes)
        sources = ', '.join(sorted({b.source for b in due}))
        self.node.get_logger().info(
            f'parameters changed at t={lockstep.format_time(t_ns)} s ({sources}): '
            + ', '.join(f'{n}: {value_text(old[n])} -> {value_text(v)}'
                        for n, v in changes.items()))
        self.applied += [Change(t_ns, n, v) for n, v in changes.items()]
        self._publish(t_ns, changes)

    def _publish(self, t_ns: int, changes: dict[str, Any]) -> None:
        from rcl_interfaces.msg import ParameterEvent
        from rclpy.parameter import Parameter
        event = ParameterEvent(node=self.node_name)
        lockstep.time_msg(t_ns, event.stamp)
        event.changed_parameters = [Parameter(n, value=v).to_parameter_msg()
                                    for n, v in changes.items()]
        self._publisher.publish(event)


# -- a run's recorded changes as a schedule --------------------------------------------------

def recorded_changes(bag_dir: str | Path) -> dict[str, list[Change]]:
    """{node name: its changes} from a bag's ``/parameter_changes`` (rosbags' reader)."""
    from rclpy.parameter import parameter_value_to_python
    from rclpy.serialization import deserialize_message
    from rcl_interfaces.msg import ParameterEvent
    from rosbags.rosbag2 import Reader
    found: dict[str, list[Change]] = {}
    with Reader(Path(bag_dir)) as reader:
        connections = [c for c in reader.connections if c.topic == CHANGES_TOPIC]
        if not connections:                 # (rosbags reads every topic for an empty filter)
            return found
        for _connection, _log_ns, data in reader.messages(connections=connections):
            event = deserialize_message(bytes(data), ParameterEvent)
            at_ns = lockstep.stamp_to_ns(event.stamp)
            found.setdefault(event.node.lstrip('/'), []).extend(
                Change(at_ns, p.name, plain(parameter_value_to_python(p.value)))
                for p in event.changed_parameters)
    return found


def schedule_text(changes: dict[str, list[Change]]) -> str:
    """The scenario sections (params-file YAML) that replay ``changes``."""
    import yaml
    document = {node: {'ros__parameters': {SCHEDULE_PARAMETER: entries(node_changes)}}
                for node, node_changes in sorted(changes.items())}
    return yaml.safe_dump(document, default_flow_style=False, sort_keys=False) if document \
        else '# no parameter changes recorded\n'


def main(argv: list[str] | None = None) -> int:
    """``python -m gnc_sim.live_params RUN_OR_BAG``: the schedule replaying a run's changes."""
    import argparse
    parser = argparse.ArgumentParser(
        prog='python -m gnc_sim.live_params',
        description="Print the scenario sections (each node's parameter_schedule) that replay "
                    "the parameter changes recorded in a run's bag")
    parser.add_argument('run', help='a run folder (its bag/, and wall/bag/ where /parameter_changes '
                                    'joined late) or a bag folder')
    args = parser.parse_args(argv)
    path = Path(args.run)
    bags = [b for b in (path, path / 'bag', path / 'wall' / 'bag') if (b / 'metadata.yaml').exists()]
    if not bags:
        print(f'error: no bag in {path} (no metadata.yaml)', file=sys.stderr)
        return 1
    changes: dict[str, list[Change]] = {}
    for bag_dir in bags:
        for node, found in recorded_changes(bag_dir).items():
            changes[node] = sorted(changes.get(node, []) + found, key=lambda c: c.at_ns)
    sys.stdout.write(schedule_text(changes))
    return 0


if __name__ == '__main__':
    sys.exit(main())
