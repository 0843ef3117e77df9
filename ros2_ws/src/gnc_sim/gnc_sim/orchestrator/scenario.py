"""Scenario files: load, validate and resolve, before anything starts (no rclpy).

A scenario file is a ROS 2 params-file YAML (node name -> ``ros__parameters``) plus one reserved
top-level key ``scenario`` that declares the node graph (see docs/scenarios.md). Every problem is
reported as a :class:`ScenarioError` whose message starts with the dotted key that is wrong, e.g.
``scenario.nodes.plant.executable: missing``.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

RESERVED_KEY = 'scenario'
RECORDER_NAME = 'recorder'
WILDCARD_SECTION = '/**'
CLOCK_PACKAGE = 'gnc_sim'
CLOCK_EXECUTABLE = 'sim_clock'
CLOCK_MODES = ('lockstep', 'paced', 'fast')
DEFAULT_STARTUP_TIMEOUT_S = 20.0
STALL_MARGIN_S = 5.0
BAG_MODES = ('all', 'recorded', 'none')   # scenario.bag; docs/scenarios.md

_NODE_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*$')
_TOPIC_NAME = re.compile(r'^/[A-Za-z][A-Za-z0-9_]*(/[A-Za-z][A-Za-z0-9_]*)*$')
_TYPE_NAME = re.compile(r'^[A-Za-z][A-Za-z0-9_]*/(msg/)?[A-Z][A-Za-z0-9]*$')
_SCENARIO_KEYS = {
    'description': 'one line saying what the scenario is',
    'nodes': 'node name -> {package, executable}',
    'record': 'topics to record, one CSV each',
    'bag': "what the run's rosbag2 bags hold: all (every topic of the graph), recorded (the record topics) or none",
    'figures': "'module:function' computing the scenario's figures",
    'summary': 'names of the figures printed at the end of a run (default: its scalar figures)',
    'extends': 'a scenario this one changes: its sections are merged over that one\'s',
    'seed': 'default seed for every node (overridden by --seed)',
    'startup_timeout_s': 'wall seconds for the nodes to come up',
    'stall_timeout_s': 'wall seconds without a tick before the run is declared stalled',
}
# The clock's parameters the orchestrator reads: name -> (type, default); docs/clock-protocol.md.
_CLOCK_PARAMS: dict[str, tuple[type, Any]] = {
    'mode': (str, 'lockstep'),
    'step_s': (float, 0.1),
    'start_s': (float, 0.0),
    'end_s': (float, None),
    'real_time_factor': (float, 1.0),
    'ack_timeout_s': (float, 10.0),
    'startup_timeout_s': (float, 30.0),
    'participants': (list, []),
    'start_paused': (bool, False),
}


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message names the key that is wrong."""


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: started as ``<prefix>/lib/<package>/<executable>``."""

    name: str
    package: str
    executable: str
    path: Path
    params: dict[str, Any]


@dataclass(frozen=True)
class RecordSpec:
    """A recorded topic; ``type`` None means: take it from the graph at start-up. ``wall``: the topic
    carries wall-clock quantities (e.g. /guidance/timing), not reproducible from run to run, so it is
    written apart, under ``wall/`` in the run folder."""

    topic: str
    type: str | None
    csv_name: str
    wall: bool = False


@dataclass(frozen=True)
class ClockSpec:
    """What the orchestrator needs to know of the sim clock node's parameters."""

    node: str
    mode: str
    start_s: float
    end_s: float
    step_s: float
    real_time_factor: float
    ack_timeout_s: float
    startup_timeout_s: float
    participants: tuple[str, ...]
    start_paused: bool

    @property
    def ticks(self) -> int:
        """Ticks the clock publishes: N + 1 for N steps (tick 0 is the start time)."""
        step_ns = round(self.step_s * 1e9)
        span_ns = round(self.end_s * 1e9) - round(self.start_s * 1e9)
        return -(-span_ns // step_ns) + 1


@dataclass(frozen=True)
class Scenario:
    """A validated scenario, every executable resolved; ``document`` is the file as run."""

    name: str
    path: Path
    description: str
    nodes: tuple[NodeSpec, ...]
    record: tuple[RecordSpec, ...]
    figures: str | None
    seed: int | None
    clock: ClockSpec
    summary: tuple[str, ...] | None
    recorder_params: dict[str, Any]
    startup_timeout_s: float
    stall_timeout_s: float
    document: dict[str, Any] = field(repr=False)
    bag: str = 'all'

    def node(self, name: str) -> NodeSpec:
        return next(n for n in self.nodes if n.name == name)

    def node_params(self, name: str) -> dict[str, Any]:
        """The ``ros__parameters`` written to ``params/<name>.yaml``: the node's section plus
        ``use_sim_time: true``, ``seed`` if one is given, and for the clock ``start_paused: true``.
        """
        params = dict(self.recorder_params if name == RECORDER_NAME else self.node(name).params)
        if name == self.clock.node:
            params['start_paused'] = True   # the orchestrator resumes it once recording is ready
        params['use_sim_time'] = True
        if self.seed is not None:
            params['seed'] = self.seed
        return params


WALL_DIR = 'wall'    # recorded topics of wall-clock quantities (RecordSpec.wall), apart from the reproducible ones


def csv_name(topic: str) -> str:
    """'/demo/attitude_state' -> 'demo__attitude_state.csv'."""
    return topic.lstrip('/').replace('/', '__') + '.csv'


def scenarios_dir() -> Path:
    """``$GNC_ROOT/scenarios`` (the repository's scenario folder)."""
    return Path(os.environ.get('GNC_ROOT') or Path.cwd()) / 'scenarios'


def resolve_path(scenario: str | os.PathLike) -> Path:
    """A scenario name (``demo``) or a path -> the file; ScenarioError when there is none."""
    text = str(scenario)
    as_path = Path(text).expanduser()
    if as_path.suffix in ('.yaml', '.yml') or os.sep in text or as_path.is_file():
        if not as_path.is_file():
            raise ScenarioError(f"scenario file '{text}': not found")
        return as_path.resolve()
    named = scenarios_dir() / f'{text}.yaml'
    if not named.is_file():
        known = sorted(p.stem for p in scenarios_dir().glob('*.yaml'))
        raise ScenarioError(f"scenario '{text}': not found (no {named}; known scenarios: "
                            f"{', '.join(known) or 'none'})")
    return named


def load_scenario(scenario: str | os.PathLike, seed: int | None = None,
                  in_process: bool = False, overrides: list[str] | tuple[str, ...] = ()) -> Scenario:
    """Read, validate and resolve a scenario (name or path); raises ScenarioError.

    :param seed: overrides ``scenario.seed``; written as ``seed`` into every node's parameters.
    :param in_process: also check that every node can be built in-process (``NODE_CLASS``).
    :param overrides: ``NODE.PARAM=VALUE`` strings (``--set``), applied before validation; see
        :func:`apply_overrides`.
    """
    path = resolve_path(scenario)
    document = _read_extended(path, ())
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int) or seed < 0):
        raise ScenarioError(f'--seed: must be an integer >= 0, got {seed!r}')
    if overrides:
        document = apply_overrides(document, overrides)
    return validate(document, name=path.stem, path=path, seed=seed, in_process=in_process)


def _read(path: Path) -> Any:
    try:
        return yaml.safe_load(path.read_text())
    except yaml.YAMLError as exc:
        raise ScenarioError(f'{path}: not valid YAML: {_yaml_problem(exc)}') from None
    except OSError as exc:
        raise ScenarioError(f'{path}: cannot read: {exc.strerror}') from None


def _read_extended(path: Path, chain: tuple[Path, ...]) -> Any:
    """The document at ``path``, merged over the scenario its ``scenario.extends`` names (if any).

    ``extends: NAME`` (a scenario name or path) takes that scenario as the base: every mapping of
    this file is merged into the base's key by key (nested mappings too; lists and values replace),
    so a variant states only what differs. The merged document is what is validated and run.
    """
    document = _read(path)
    head = document.get(RESERVED_KEY) if isinstance(document, dict) else None
    if not isinstance(head, dict) or 'extends' not in head:
        return document
    base_name = head['extends']
    if not isinstance(base_name, str) or not base_name:
        raise ScenarioError(f'{path}: {RESERVED_KEY}.extends: must name a scenario, got {base_name!r}')
    base_path = resolve_path(base_name)
    if base_path.resolve() in [p.resolve() for p in chain + (path,)]:
        raise ScenarioError(f'{path}: {RESERVED_KEY}.extends: {base_name!r} extends itself '
                            f'(through {" -> ".join(p.stem for p in chain + (path,))})')
    base = _read_extended(base_path, chain + (path,))
    if not isinstance(base, dict):
        raise ScenarioError(f'{base_path}: must be a mapping (extended by {path})')
    document = dict(document, **{RESERVED_KEY: {k: v for k, v in head.items() if k != 'extends'}})
    return _merged(base, document)


def _merged(base: dict, changes: dict) -> dict:
    out = dict(base)
    for key, value in changes.items():
        out[key] = _merged(out[key], value) if isinstance(value, dict) and isinstance(out.get(key), dict) else value
    return out


def apply_overrides(document: Any, overrides: list[str] | tuple[str, ...]) -> dict:
    """A copy of a scenario document with ``NODE.PARAM=VALUE`` overrides applied (``--set``).

    PARAM may be dotted (``guidance.weights.final.H=[1000, 1000, 1000, 1, 1, 1]`` sets the nested
    parameter ``weights.final.H`` of node ``guidance``). VALUE is read as YAML (``paper`` is a
    string, ``2`` an integer, ``2.0`` a float, ``[1, 2]`` a list, ``true`` a boolean), then the
    document is validated as a whole, so a bad value is reported like one in the file. The node
    must be declared in ``scenario.nodes`` (or be the ``recorder``). The overrides are kept in the
    run folder's scenario.yaml, so a run can be repeated from its folder alone.
    """
    if not isinstance(document, dict):
        return document                      # validate() reports it
    result = dict(document)
    head = result.get(RESERVED_KEY)
    nodes = head.get('nodes') if isinstance(head, dict) else None
    declared = set(nodes) if isinstance(nodes, dict) else set()     # a malformed head: validate() says so
    for text in overrides:
        target, sep, raw = str(text).partition('=')
        node, dot, dotted = target.strip().partition('.')
        if not sep or not dot or not dotted or not node:
            raise ScenarioError(f"--set {text!r}: expected NODE.PARAM=VALUE, e.g. guidance.process_model=paper")
        if node not in declared | {RECORDER_NAME}:
            raise ScenarioError(f"--set {text!r}: no node '{node}' in {RESERVED_KEY}.nodes "
                                f"({', '.join(sorted(declared))})")
        try:
            value = yaml.safe_load(raw) if raw.strip() else ''
        except yaml.YAMLError as exc:
            raise ScenarioError(f'--set {text!r}: value is not valid YAML: {_yaml_problem(exc)}') from None
        keys = dotted.split('.')
        section = dict(result.get(node) or {})
        params = section.get('ros__parameters')
        params = _set_nested(dict(params) if isinstance(params, dict) else {}, keys, value)
        section['ros__parameters'] = params
        result[node] = section
    return result


def _set_nested(mapping: dict, keys: list[str], value: Any) -> dict:
    """mapping with mapping[k0][k1]...[kn] = value (copies along the path; dotted keys split too)."""
    head, rest = keys[0], keys[1:]
    if not rest:
        mapping[head] = value
        return mapping
    child = mapping.get(head)
    mapping[head] = _set_nested(dict(child) if isinstance(child, dict) else {}, rest, value)
    return mapping


def _yaml_problem(exc: yaml.YAMLError) -> str:
    mark = getattr(exc, 'problem_mark', None)
    problem = getattr(exc, 'problem', None) or str(exc)
    if mark is None:
        return problem
    return f'line {mark.line + 1}, column {mark.column + 1}: {problem}'


def validate(document: Any, name: str, path: Path, seed: int | None = None,
             in_process: bool = False) -> Scenario:
    """Check a parsed scenario document and resolve its executables (see load_scenario)."""
    if not isinstance(document, dict):
        raise ScenarioError(f'{path}: must be a mapping of node sections plus a '
                            f"'{RESERVED_KEY}' key, got {_type_name(document)}")
    head = _mapping(document, RESERVED_KEY)
    _no_unknown_keys(head, RESERVED_KEY, _SCENARIO_KEYS)
    description = _optional(head, 'description', str, RESERVED_KEY, '')
    specs = _node_entries(_mapping(head, 'nodes', RESERVED_KEY))
    sections = _sections(document, [n for n, _, _ in specs])
    nodes = tuple(_resolve_node(n, pkg, exe, sections.get(n, {}), in_process)
                  for n, pkg, exe in specs)
    clock = _clock_spec(nodes, sections)
    record = _record_entries(head.get('record', []))
    bag = _bag_mode(head.get('bag', 'all'))
    figures = _figures(head.get('figures'))
    summary = _summary(head.get('summary'))
    scenario_seed = _optional(head, 'seed', int, RESERVED_KEY, None)
    if scenario_seed is not None and scenario_seed < 0:
        raise ScenarioError(f'{RESERVED_KEY}.seed: must be >= 0, got {scenario_seed}')
    startup = _positive(head, 'startup_timeout_s', DEFAULT_STARTUP_TIMEOUT_S)
    stall = _positive(head, 'stall_timeout_s', _default_stall_timeout_s(clock))
    effective_seed = seed if seed is not None else scenario_seed
    as_run = dict(document)
    if effective_seed is not None:
        as_run[RESERVED_KEY] = {**head, 'seed': effective_seed}
    return Scenario(name=name, path=path, description=description, nodes=nodes, record=record,
                    figures=figures, seed=effective_seed, clock=clock, summary=summary,
                    recorder_params=sections.get(RECORDER_NAME, {}), startup_timeout_s=startup,
                    stall_timeout_s=stall, document=as_run, bag=bag)


def _type_name(value: Any) -> str:
    names = {dict: 'a mapping', list: 'a list', str: 'a string', bool: 'a boolean',
             int: 'an integer', float: 'a number', type(None): 'nothing (null)'}
    return names.get(type(value), type(value).__name__)


def _mapping(parent: dict, key: str, where: str = '') -> dict:
    full = f'{where}.{key}' if where else key
    if key not in parent:
        raise ScenarioError(f'{full}: missing')
    value = parent[key]
    if not isinstance(value, dict):
        raise ScenarioError(f'{full}: must be a mapping, got {_type_name(value)}')
    return value


def _no_unknown_keys(mapping: dict, where: str, allowed) -> None:
    for key in mapping:
        if key not in allowed:
            raise ScenarioError(f"{where}.{key}: unknown key (allowed: {', '.join(allowed)})")


def _optional(mapping: dict, key: str, kind: type, where: str, default: Any) -> Any:
    if key not in mapping:
        return default
    value = mapping[key]
    if not _is_kind(value, kind):
        raise ScenarioError(f'{where}.{key}: must be {_type_name(kind())}, '
                            f'got {_type_name(value)} ({value!r})')
    return value


def _is_kind(value: Any, kind: type) -> bool:
    if kind is float:
        return isinstance(value, float) and math.isfinite(value)
    if kind is int:
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, kind)


def _positive(head: dict, key: str, default: float) -> float:
    if key not in head:
        return default
    value = head[key]
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not value > 0 \
            or not math.isfinite(value):
        raise ScenarioError(f'{RESERVED_KEY}.{key}: must be a number > 0, got {value!r}')
    return float(value)


def _node_entries(nodes: dict) -> list[tuple[str, str, str]]:
    if not nodes:
        raise ScenarioError(f'{RESERVED_KEY}.nodes: must declare at least one node')
    entries = []
    for name, entry in nodes.items():
        where = f'{RESERVED_KEY}.nodes.{name}'
        if not isinstance(name, str) or not _NODE_NAME.match(name):
            raise ScenarioError(f'{where}: not a valid ROS node name (letters, digits, _; '
                                'starting with a letter)')
        if name == RECORDER_NAME:
            raise ScenarioError(f"{where}: '{RECORDER_NAME}' is reserved for the "
                                "orchestrator's own recorder")
        if not isinstance(entry, dict):
            raise ScenarioError(f'{where}: must be a mapping {{package: ..., executable: ...}}, '
                                f'got {_type_name(entry)}')
        _no_unknown_keys(entry, where, ('package', 'executable'))
        for key in ('package', 'executable'):
            if key not in entry:
                raise ScenarioError(f'{where}.{key}: missing')
            if not isinstance(entry[key], str) or not entry[key]:
                raise ScenarioError(f'{where}.{key}: must be a non-empty string, '
                                    f'got {_type_name(entry[key])} ({entry[key]!r})')
        entries.append((name, entry['package'], entry['executable']))
    return entries


def _sections(document: dict, node_names: list[str]) -> dict[str, dict]:
    """Node sections -> their ``ros__parameters`` (the ``/**`` section merged under each)."""
    known = set(node_names) | {RECORDER_NAME}
    raw: dict[str, dict] = {}
    for key, section in document.items():
        if key == RESERVED_KEY:
            continue
        if key != WILDCARD_SECTION and key not in known:
            raise ScenarioError(f"{key}: section for an undeclared node (declared in "
                                f"{RESERVED_KEY}.nodes: {', '.join(node_names)})")
        if not isinstance(section, dict):
            raise ScenarioError(f'{key}: must be a mapping with ros__parameters, '
                                f'got {_type_name(section)}')
        _no_unknown_keys(section, key, ('ros__parameters',))
        params = _mapping(section, 'ros__parameters', str(key))
        _check_param_values(params, f'{key}.ros__parameters')
        raw[key] = params
    shared = raw.pop(WILDCARD_SECTION, {})
    return {name: _merge(shared, raw.get(name, {})) for name in known if shared or name in raw}


def _merge(base: dict, over: dict) -> dict:
    merged = dict(base)
    for key, value in over.items():
        if isinstance(value, dict) and isinstance(merged.get(key), dict):
            merged[key] = _merge(merged[key], value)
        else:
            merged[key] = value
    return merged


def _check_param_values(params: dict, where: str) -> None:
    """ROS parameter values: bool, int, float, string, homogeneous lists; nested = dotted."""
    for key, value in params.items():
        here = f'{where}.{key}'
        if not isinstance(key, str) or not key:
            raise ScenarioError(f'{here}: parameter names must be strings')
        if isinstance(value, dict):
            _check_param_values(value, here)
        elif isinstance(value, list):
            _check_param_list(value, here)
        elif value is None:
            raise ScenarioError(f'{here}: has no value (null is not a ROS parameter value)')
        elif isinstance(value, float) and not math.isfinite(value):
            raise ScenarioError(f'{here}: must be finite, got {value}')
        elif not isinstance(value, (bool, int, float, str)):
            raise ScenarioError(f'{here}: {_type_name(value)} is not a ROS parameter value')


def _check_param_list(value: list, where: str) -> None:
    if not value:
        raise ScenarioError(f'{where}: an empty list has no ROS parameter type; leave it out')
    kinds = {_param_kind(v) for v in value}
    if None in kinds:
        raise ScenarioError(f'{where}: list items must be booleans, integers, numbers or '
                            f'strings, got {value!r}')
    if kinds == {int, float}:
        raise ScenarioError(f'{where}: list mixes integers and floating-point numbers; '
                            f'write every item as a float (0.0, not 0): {value!r}')
    if len(kinds) > 1:
        raise ScenarioError(f'{where}: list items must all have one type, got {value!r}')


def _param_kind(value: Any) -> type | None:
    for kind in (bool, int, float, str):
        if type(value) is kind:
            return kind
    return None


def _resolve_node(name: str, package: str, executable: str, params: dict,
                  in_process: bool) -> NodeSpec:
    where = f'{RESERVED_KEY}.nodes.{name}'
    path = executable_path(package, executable, where)
    if in_process:
        node_class(package, executable, where)
    return NodeSpec(name=name, package=package, executable=executable, path=path, params=params)


def executable_path(package: str, executable: str, where: str) -> Path:
    """``<prefix>/lib/<package>/<executable>``, the file ``ros2 run`` starts."""
    from ament_index_python.packages import PackageNotFoundError, get_package_prefix
    try:
        prefix = Path(get_package_prefix(package))
    except (PackageNotFoundError, ValueError):
        raise ScenarioError(f"{where}.package: unknown package '{package}' (not in the ament "
                            'index; run ./gnc setup or source env.sh)') from None
    lib = prefix / 'lib' / package
    path = lib / executable
    if not (path.is_file() and os.access(path, os.X_OK)):
        found = sorted(p.name for p in lib.iterdir() if p.is_file() and os.access(p, os.X_OK)) \
            if lib.is_dir() else []
        raise ScenarioError(f"{where}.executable: package '{package}' has no executable "
                            f"'{executable}' (it has: {', '.join(found) or 'none'})")
    return path


def node_class(package: str, executable: str, where: str = 'node') -> type:
    """The ``NODE_CLASS`` of the module behind a console script (for --in-process)."""
    try:
        points = importlib.metadata.distribution(package).entry_points
    except importlib.metadata.PackageNotFoundError:
        raise ScenarioError(f"{where}: package '{package}' has no Python distribution, so it "
                            'cannot run --in-process') from None
    point = next((p for p in points if p.group == 'console_scripts' and p.name == executable),
                 None)
    if point is None:
        raise ScenarioError(f"{where}.executable: '{executable}' is not a console_scripts entry "
                            f"point of '{package}', so it cannot run --in-process")
    module_name = point.value.split(':')[0]
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the scenario's problem
        raise ScenarioError(f"{where}: cannot import '{module_name}': {exc}") from None
    cls = getattr(module, 'NODE_CLASS', None)
    if cls is None:
        raise ScenarioError(f"{where}: module '{module_name}' defines no NODE_CLASS, so it "
                            'cannot run --in-process')
    return cls


def _clock_spec(nodes: tuple[NodeSpec, ...], sections: dict[str, dict]) -> ClockSpec:
    clocks = [n for n in nodes if (n.package, n.executable) == (CLOCK_PACKAGE, CLOCK_EXECUTABLE)]
    if len(clocks) != 1:
        raise ScenarioError(f'{RESERVED_KEY}.nodes: needs exactly one sim clock (a node with '
                            f'package {CLOCK_PACKAGE}, executable {CLOCK_EXECUTABLE}), '
                            f'found {len(clocks)}')
    clock = clocks[0]
    where = f'{clock.name}.ros__parameters'
    values = {key: _clock_param(clock.params, key, kind, default, where)
              for key, (kind, default) in _CLOCK_PARAMS.items()}
    if values['end_s'] is None:
        raise ScenarioError(f'{where}.end_s: missing (sim time at which the run ends, s)')
    if values['mode'] not in CLOCK_MODES:
        raise ScenarioError(f"{where}.mode: must be one of {', '.join(CLOCK_MODES)}, "
                            f"got '{values['mode']}'")
    _check_clock_numbers(values, where)
    participants = tuple(values.pop('participants'))
    _check_participants(participants, values['mode'], nodes, sections, where)
    if values['mode'] == 'lockstep':
        _check_periods(nodes, sections, values['step_s'], values['start_s'])
    return ClockSpec(node=clock.name, participants=participants, **values)


def _check_periods(nodes, sections, step_s: float, start_s: float) -> None:
    """Each node's ``lockstep_period_s`` (if set) against the clock's step: the clock would
    refuse it only once that participant's first ack arrives (docs/clock-protocol.md)."""
    from gnc_sim.clock import core as clock_core
    step_ns = clock_core.seconds_to_ns('step_s', step_s)
    start_ns = clock_core.seconds_to_ns('start_s', start_s)
    for node in nodes:
        value = sections.get(node.name, {}).get(clock_core.PERIOD_PARAMETER)
        if value is None:
            continue
        key = f'{node.name}.ros__parameters.{clock_core.PERIOD_PARAMETER}'
        try:
            problem = clock_core.period_problem(clock_core.period_ns_from_seconds(value),
                                                step_ns, start_ns)
        except clock_core.ConfigError as exc:
            problem = str(exc).split(': ', 1)[1]
        if problem:
            raise ScenarioError(f'{key}: {problem}')


def _clock_param(params: dict, key: str, kind: type, default: Any, where: str) -> Any:
    if key not in params:
        return default
    value = params[key]
    if kind is float and _is_kind(value, int):
        return float(value)             # the clock declares its numbers dynamically typed
    if kind is list:
        if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
            raise ScenarioError(f'{where}.{key}: must be a list of node names, got {value!r}')
        return value
    if not _is_kind(value, kind):
        raise ScenarioError(f'{where}.{key}: must be {_type_name(kind())}, '
                            f'got {_type_name(value)} ({value!r})')
    return value


def _check_clock_numbers(values: dict, where: str) -> None:
    for key in ('step_s', 'real_time_factor', 'ack_timeout_s', 'startup_timeout_s'):
        if not values[key] > 0:
            raise ScenarioError(f'{where}.{key}: must be > 0, got {values[key]}')
    if not values['end_s'] > values['start_s']:
        raise ScenarioError(f"{where}.end_s: must be > start_s ({values['start_s']}), "
                            f"got {values['end_s']}")


def _check_participants(participants: tuple[str, ...], mode: str, nodes, sections,
                        where: str) -> None:
    if mode != 'lockstep':
        return
    if RECORDER_NAME not in participants:
        raise ScenarioError(f"{where}.participants: must include '{RECORDER_NAME}' (the "
                            "orchestrator's recorder is a lockstep participant, so the clock "
                            f'cannot outrun it), got {list(participants)}')
    renamed = {sections.get(n.name, {}).get('participant_name', n.name): n.name for n in nodes}
    renamed[sections.get(RECORDER_NAME, {}).get('participant_name', RECORDER_NAME)] = \
        RECORDER_NAME
    for name in participants:
        if name not in renamed:
            raise ScenarioError(f"{where}.participants: unknown node '{name}' (declared in "
                                f"{RESERVED_KEY}.nodes: {', '.join(n.name for n in nodes)}; "
                                f'plus {RECORDER_NAME})')
    if len(set(participants)) != len(participants):
        raise ScenarioError(f'{where}.participants: names a participant twice: '
                            f'{list(participants)}')


def _default_stall_timeout_s(clock: ClockSpec) -> float:
    """Longer than the clock's own ack timeout (so the clock names the culprit first)."""
    tick_wall_s = clock.step_s / clock.real_time_factor if clock.mode == 'paced' else 0.0
    return max(clock.ack_timeout_s, 3.0 * tick_wall_s) + STALL_MARGIN_S


def _record_entries(record: Any) -> tuple[RecordSpec, ...]:
    where = f'{RESERVED_KEY}.record'
    if not isinstance(record, list):
        raise ScenarioError(f'{where}: must be a list of topics, got {_type_name(record)}')
    specs = [_record_entry(item, f'{where}[{i}]') for i, item in enumerate(record)]
    seen: set[str] = set()
    for spec in specs:
        if spec.topic in seen:
            raise ScenarioError(f"{where}: topic '{spec.topic}' listed twice")
        seen.add(spec.topic)
    return tuple(specs)


def _record_entry(item: Any, where: str) -> RecordSpec:
    if isinstance(item, dict):
        _no_unknown_keys(item, where, ('topic', 'type', 'wall'))
        if 'topic' not in item:
            raise ScenarioError(f'{where}.topic: missing')
        topic, type_name, wall = item['topic'], item.get('type'), item.get('wall', False)
        if not isinstance(wall, bool):
            raise ScenarioError(f'{where}.wall: must be true or false, got {wall!r}')
        if type_name is not None and (not isinstance(type_name, str)
                                      or not _TYPE_NAME.match(type_name)):
            raise ScenarioError(f"{where}.type: must be a message type like "
                                f"'gnc_msgs/msg/AttitudeState', got {type_name!r}")
        if type_name is not None:
            _check_importable(type_name, f'{where}.type')
    else:
        topic, type_name, wall = item, None, False
    if not isinstance(topic, str) or not _TOPIC_NAME.match(topic):
        raise ScenarioError(f"{where}: must be an absolute topic name like '/demo/state', "
                            f'got {topic!r}')
    name = csv_name(topic)
    return RecordSpec(topic=topic, type=type_name, csv_name=f'{WALL_DIR}/{name}' if wall else name, wall=wall)


def _bag_mode(value: Any) -> str:
    if not isinstance(value, str) or value not in BAG_MODES:
        raise ScenarioError(f"{RESERVED_KEY}.bag: must be one of {', '.join(BAG_MODES)} (all: every "
                            'topic of the graph; recorded: the topics of scenario.record; none: no '
                            f'bag), got {value!r}')
    return value


def _check_importable(type_name: str, where: str) -> None:
    from gnc_sim.msgconv import import_message_type
    try:
        import_message_type(type_name)
    except (ImportError, ValueError) as exc:
        raise ScenarioError(f'{where}: unknown message type {type_name!r} ({exc})') from None


def _summary(names: Any) -> tuple[str, ...] | None:
    where = f'{RESERVED_KEY}.summary'
    if names is None:
        return None
    if not isinstance(names, list) or not all(isinstance(n, str) and n for n in names):
        raise ScenarioError(f'{where}: must be a list of figure names, got {names!r}')
    return tuple(names)


def _figures(spec: Any) -> str | None:
    where = f'{RESERVED_KEY}.figures'
    if spec is None:
        return None
    if not isinstance(spec, str) or spec.count(':') != 1:
        raise ScenarioError(f"{where}: must be 'package.module:function', got {spec!r}")
    figures_function(spec)
    return spec


def figures_function(spec: str):
    """'pkg.module:function' -> the callable; ScenarioError naming scenario.figures if not."""
    where = f'{RESERVED_KEY}.figures'
    module_name, attr = spec.split(':')
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the scenario's problem
        raise ScenarioError(f"{where}: cannot import module '{module_name}': {exc}") from None
    function = getattr(module, attr, None)
    if not callable(function):
        raise ScenarioError(f"{where}: module '{module_name}' has no function '{attr}'")
    return function
