"""A node's parameters read from a params dict without ROS: the same declarations and validation.

Every node declares its parameters through ``gnc_sim.lockstep.declare(node, name, default, ...)``,
which calls ``node.declare_parameter``. ``OfflineParameters`` answers that call from a plain dict
(a node's ``ros__parameters``, nested or with dotted names) instead of a running node, so that a
node's own ``*_config(node)`` function validates a params file offline: a figures function
rebuilding what a node computed, or a check that must refuse what the node would refuse
(``python -m gnc_sim.orchestrator check`` runs each node module's ``declare_parameters`` on it).

Names given but never declared are typos (rclpy would ignore them silently): :func:`unknown_parameter`
says so, with the nearest declared name; the scenario check and the node shell
(``gnc_sim.lockstep.refuse_undeclared``) both use it.
"""

from __future__ import annotations

import difflib
from typing import Any, Iterable

# Declared by rclpy itself on every node (not by the node's code).
RCLPY_PARAMETERS = frozenset({'use_sim_time', 'start_type_description_service'})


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
    """Stands in for a node in ``declare_parameter`` calls; ``declared`` lists the names asked for.

    :param name: the node's name (``get_name()``, e.g. the default of ``participant_name``).
    """

    def __init__(self, params: dict, name: str = 'node') -> None:
        self.values = flatten(params)
        self.declared: list[str] = []
        self._name = name

    def get_name(self) -> str:
        return self._name

    def declare_parameter(self, name: str, default: Any = None, descriptor: Any = None) -> _Value:
        self.declared.append(name)
        return _Value(self.values.get(name, default))

    def undeclared(self) -> list[str]:
        """Names given but never declared (typos, or parameters of another node)."""
        return sorted(set(self.values) - set(self.declared) - RCLPY_PARAMETERS)


def nearest(name: str, names: Iterable[str]) -> str | None:
    """The name of ``names`` closest to ``name`` (difflib), None if none is close."""
    matches = difflib.get_close_matches(name, sorted(set(names)), n=1, cutoff=0.6)
    return matches[0] if matches else None


def unknown_parameter(name: str, node: str, executable: str, declared: Iterable[str]) -> str:
    """"unknown parameter 'x' of node 'n' (exe); did you mean 'y'?" (or the names it has)."""
    declared = sorted(set(declared) | RCLPY_PARAMETERS)
    guess = nearest(name, declared)
    hint = f"did you mean '{guess}'?" if guess else f"it declares: {', '.join(declared)}"
    return f"unknown parameter '{name}' of node '{node}' ({executable}); {hint}"
