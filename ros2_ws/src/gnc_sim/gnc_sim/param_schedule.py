"""Timed parameter changes, the ROS-free part of live parameters (``gnc_sim.live_params``).

A change is (sim time it applies from [ns], parameter name, value). ``ros2 param set`` on a
running node makes one (applied from the node's next tick, recorded on ``/parameter_changes``);
a node's ``parameter_schedule`` parameter lists them for a rerun, one string per change::

    parameter_schedule: ['12.3 gain 0.0002', '30.0 dipole_limit_am2 0.25']

``AT_S NAME VALUE``: the sim time [s] from which it applies (the first tick at or after it),
the parameter, and its value as YAML (what ``ros2 param set NODE NAME VALUE`` would send).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable

import yaml

NS_PER_S = 1_000_000_000
SCHEDULE_PARAMETER = 'parameter_schedule'
CHANGES_TOPIC = '/parameter_changes'


class ScheduleError(ValueError):
    """A malformed ``parameter_schedule`` entry; the message names it."""


@dataclass(frozen=True)
class Change:
    """One timed change: ``name`` takes ``value`` from sim time ``at_ns`` on."""

    at_ns: int
    name: str
    value: Any

    def entry(self) -> str:
        """The ``parameter_schedule`` string that makes this change again."""
        return f'{seconds_text(self.at_ns)} {self.name} {value_text(self.value)}'


def seconds_text(t_ns: int) -> str:
    """Integer ns as the shortest decimal seconds that round back to the same ns."""
    text = repr(t_ns / NS_PER_S)
    return text if round(float(text) * NS_PER_S) == t_ns else f'{t_ns}e-9'


def value_text(value: Any) -> str:
    """A parameter value as one line of YAML that reads back to the same value."""
    if isinstance(value, tuple):
        value = list(value)
    if type(value).__name__ == 'array':          # array.array of an rclpy array parameter
        value = value.tolist()
    text = yaml.safe_dump(value, default_flow_style=True, width=math.inf).strip()
    return text[:-4].strip() if text.endswith('\n...') or text.endswith(' ...') else text


def parse_entry(text: Any, index: int) -> Change:
    """``'AT_S NAME VALUE'`` -> Change; ScheduleError naming the entry if malformed."""
    where = f'{SCHEDULE_PARAMETER}[{index}]'
    if not isinstance(text, str):
        raise ScheduleError(f"{where}: must be a string 'AT_S NAME VALUE', got {text!r}")
    parts = text.strip().split(None, 2)
    if len(parts) != 3:
        raise ScheduleError(f"{where}: must be 'AT_S NAME VALUE' (e.g. '12.3 gain 0.0002'), "
                            f'got {text!r}')
    at_text, name, value_yaml = parts
    try:
        at_s = float(at_text)
    except ValueError:
        raise ScheduleError(f'{where}: the time {at_text!r} is not a number of seconds') from None
    if not math.isfinite(at_s) or at_s < 0.0:
        raise ScheduleError(f'{where}: the time must be a finite number >= 0 s, got {at_text!r}')
    try:
        value = yaml.safe_load(value_yaml)
    except yaml.YAMLError:
        value = value_yaml                          # as ros2 param set: a plain string
    return Change(round(at_s * NS_PER_S), name, value)


def parse_schedule(entries: Iterable[Any]) -> list[Change]:
    """Every entry parsed, in time order (entries of the same time keep their order)."""
    changes = [parse_entry(text, i) for i, text in enumerate(entries or [])]
    return sorted(changes, key=lambda c: c.at_ns)


def entries(changes: Iterable[Change]) -> list[str]:
    return [c.entry() for c in changes]
