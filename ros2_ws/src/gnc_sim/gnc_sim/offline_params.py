"""A node's parameters read from a params dict without ROS: the same declarations and validation.

Every node declares its parameters through ``gnc_sim.lockstep.declare(node, name, default, ...)``,
which calls ``node.declare_parameter``. ``OfflineParameters`` answers that call from a plain dict
(a node's ``ros__parameters``, nested or with dotted names) instead of a running node, so that a
node's own ``*_config(node)`` function validates a params file offline: a figures function
rebuilding what a node computed, or a check that must refuse what the node would refuse.
"""

from __future__ import annotations

from typing import Any


def flatten(params: dict, prefix: str = '') -> dict[str, Any]:
    """{'a': {'b': 1}} -> {'a.b': 1} (ROS 2's nested parameter names)."""
    out: dict[str, Any] = {}
    for key, value in params.items():
        if isinstance(value, dict):
            out.update(flatten(value, f'{prefix}{key}.'))
        else:
            out[f'{prefix}{key}'] = value
    return out


class _Value:
    def __init__(self, value: Any) -> None:
        self.value = value


class OfflineParameters:
    """Stands in for a node in ``declare_parameter`` calls; ``declared`` lists the names asked for."""

    def __init__(self, params: dict) -> None:
        self.values = flatten(params)
        self.declared: list[str] = []

    def declare_parameter(self, name: str, default: Any = None, descriptor: Any = None) -> _Value:
        self.declared.append(name)
        return _Value(self.values.get(name, default))

    def undeclared(self) -> list[str]:
        """Names given but never declared (typos, or parameters of another node)."""
        return sorted(set(self.values) - set(self.declared))
