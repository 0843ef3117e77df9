"""Scenario files: load, validate and resolve, before anything starts (no rclpy).

A scenario file is a ROS 2 params-file YAML (node name -> ``ros__parameters``) plus one reserved
top-level key ``scenario`` that declares the node graph (see docs/scenarios.md). Every problem is
reported as a :class:`ScenarioError` whose message starts with the dotted key that is wrong, e.g.
``scenario.nodes.plant.executable: missing``. Each node's parameters are checked by the node's own
start-up code run offline (its module's ``declare_parameters``), so a value it would refuse and a
name it does not declare are refused here; numbers are read as YAML 1.2 numbers (``6e2``).
"""

from __future__ import annotations

import importlib
import importlib.metadata
import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterator

import yaml

from gnc_sim.offline_params import flatten, nearest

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
    'ack_senders': (list, []),
}


class ScenarioError(ValueError):
    """A scenario file that cannot be run; the message names the key that is wrong."""


# -- YAML with YAML 1.2 numbers ----------------------------------------------------------------
# PyYAML resolves plain scalars by YAML 1.1, where 6e2 and 1.0e5 are strings (its floats need a
# dot and a signed exponent), 0755 is octal and 1_000 an integer. Scenario files and --set values
# are read with the YAML 1.2 core schema's numbers instead (as ROS's own params-file parser reads
# 6e2: a double): integers [-+]?[0-9]+, 0o17, 0x1F; floats with an optional dot and exponent,
# .inf, -.inf, .nan. YAML 1.1's timestamps are not resolved either (2025-01-01T00:00:00 is a
# string, as in YAML 1.2 and for ROS). Booleans (also yes/no/on/off, which ROS's parser takes
# too) and nulls are PyYAML's; other text stays a string.
_INT_TAG = 'tag:yaml.org,2002:int'
_FLOAT_TAG = 'tag:yaml.org,2002:float'
_TIMESTAMP_TAG = 'tag:yaml.org,2002:timestamp'
_YAML12_INT = re.compile(r'^(?:[-+]?[0-9]+|0o[0-7]+|0x[0-9a-fA-F]+)$')
_YAML12_FLOAT = re.compile(r'^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?'
                           r'|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$')
_NUMBER_START = list('-+0123456789.')


def _yaml12_numbers(cls, keep_yaml11: bool = False):
    """``cls`` (a PyYAML loader or dumper class) with YAML 1.2 core-schema number resolution;
    ``keep_yaml11``: and YAML 1.1's too (a dumper then quotes what either would read as no string)."""
    dropped = () if keep_yaml11 else (_INT_TAG, _FLOAT_TAG, _TIMESTAMP_TAG)
    cls.yaml_implicit_resolvers = {
        first: [(tag, regexp) for tag, regexp in resolvers if tag not in dropped]
        for first, resolvers in yaml.SafeLoader.yaml_implicit_resolvers.items()}
    cls.add_implicit_resolver(_INT_TAG, _YAML12_INT, _NUMBER_START)      # before floats: 5 is an int
    cls.add_implicit_resolver(_FLOAT_TAG, _YAML12_FLOAT, _NUMBER_START)
    return cls


@_yaml12_numbers
class ScenarioLoader(yaml.SafeLoader):
    """``yaml.SafeLoader`` with YAML 1.2 numbers (see above)."""

    def construct_yaml_int(self, node):
        text = self.construct_scalar(node)
        if text.startswith(('0o', '0x')):
            return int(text[2:], 8 if text[1] == 'o' else 16)
        return int(text, 10)            # 0755 is 755, not octal


ScenarioLoader.add_constructor(_INT_TAG, ScenarioLoader.construct_yaml_int)


class ScenarioDumper(yaml.SafeDumper):
    """``yaml.SafeDumper`` that quotes the strings ScenarioLoader would read as numbers ('6e2'),
    and those a YAML 1.1 reader would ('1_000', '2025-01-01T00:00:00'), so both read them back."""


_yaml12_numbers(ScenarioDumper, keep_yaml11=True)


def load_yaml(text: str) -> Any:
    """YAML text -> data, numbers by YAML 1.2 (``6e2`` is 600.0); what scenario files, --set values
    and the run folder's files are read with."""
    return yaml.load(text, Loader=ScenarioLoader)   # noqa: S506 - a SafeLoader subclass


def dump_yaml(data: Any, **kwargs) -> str:
    """data -> YAML text that :func:`load_yaml` (and ROS's params-file parser) read back the same."""
    return yaml.dump(data, Dumper=ScenarioDumper, **kwargs)


@dataclass(frozen=True)
class NodeSpec:
    """One node of the graph: started as ``<prefix>/lib/<package>/<executable>``."""

    name: str
    package: str
    executable: str
    path: Path
    params: dict[str, Any]
    # Every parameter name the node declares with these params (its module's declare_parameters run
    # offline, plus rclpy's own); None: unknown (a node without that function).
    declared: frozenset[str] | None = None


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
    # the clock's ack_senders: as given, else 'participant=node' for each participant renamed by
    # its node's participant_name (the clock takes a participant's acks only from its node)
    ack_senders: tuple[str, ...] = ()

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
    recorder_declared: frozenset[str] | None = None
    warnings: tuple[str, ...] = ()       # what check and the run report but do not refuse (model_warnings)
    # topics whose writers a node waits on (wait_for_all_acked): fast heartbeat (delivered_topics)
    delivered_topics: tuple[str, ...] = ()

    def node(self, name: str) -> NodeSpec:
        return next(n for n in self.nodes if n.name == name)

    def node_params(self, name: str) -> dict[str, Any]:
        """The ``ros__parameters`` written to ``params/<name>.yaml``: the node's section (with the
        ``/**`` names it declares) plus ``use_sim_time: true``, ``seed`` if one is given and the
        node declares it, and for the clock ``start_paused: true``.
        """
        declared = self.recorder_declared if name == RECORDER_NAME else self.node(name).declared
        params = dict(self.recorder_params if name == RECORDER_NAME else self.node(name).params)
        if name == self.clock.node:
            params['start_paused'] = True   # the orchestrator resumes it once recording is ready
            if self.clock.ack_senders and not params.get('ack_senders'):
                params['ack_senders'] = list(self.clock.ack_senders)   # renamed participants
        params['use_sim_time'] = True
        if self.seed is not None:
            params['seed'] = self.seed
        # A node gets only what it declares: the /** names it has and the seed if it takes one (its
        # own section's names were all checked to be declared: an undeclared one is refused).
        return params if declared is None else _only_declared(params, declared)


WALL_DIR = 'wall'    # recorded topics of wall-clock quantities (RecordSpec.wall), apart from the reproducible ones


def _only_declared(params: dict, declared: frozenset[str], prefix: str = '') -> dict:
    out = {}
    for key, value in params.items():
        if isinstance(value, dict):
            inner = _only_declared(value, declared, f'{prefix}{key}.')
            if inner:
                out[key] = inner
        elif f'{prefix}{key}' in declared:
            out[key] = value
    return out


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
    return validate(document, name=path.stem, path=path, seed=seed, in_process=in_process,
                    set_by=_override_targets(overrides))


def _override_targets(overrides) -> dict[tuple[str, str], str]:
    """(node, dotted parameter) -> the --set text that set it (the last one wins)."""
    targets = {}
    for text in overrides or ():
        target = str(text).partition('=')[0].strip()
        node, _, dotted = target.partition('.')
        targets[(node, dotted)] = str(text)
    return targets


def _read(path: Path) -> Any:
    try:
        return load_yaml(path.read_text())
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
    parameter ``weights.final.H`` of node ``guidance``). VALUE is read as YAML with YAML 1.2
    numbers (``paper`` is a string, ``2`` an integer, ``2.0`` and ``6e2`` floats, ``[1, 2]`` a list,
    ``true`` a boolean), then the document is validated as a whole, so a bad value is reported like
    one in the file (and a parameter the node does not declare names the --set). The node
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
            value = load_yaml(raw) if raw.strip() else ''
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
             in_process: bool = False, set_by: dict[tuple[str, str], str] | None = None) -> Scenario:
    """Check a parsed scenario document and resolve its executables (see load_scenario).

    Each node's parameters are checked by the node's own code, offline (its module's
    ``declare_parameters`` on ``gnc_sim.offline_params.OfflineParameters``, the clock's arithmetic
    included), and a name the node does not declare is refused with the nearest one it does.
    ``set_by``: (node, parameter) -> the --set text that gave it (named in an unknown-name error).
    """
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
    scenario_seed = _optional(head, 'seed', int, RESERVED_KEY, None)
    if scenario_seed is not None and scenario_seed < 0:
        raise ScenarioError(f'{RESERVED_KEY}.seed: must be >= 0, got {scenario_seed}')
    effective_seed = seed if seed is not None else scenario_seed
    nodes, recorder_declared, configs = _check_node_parameters(document, nodes, sections, effective_seed,
                                                               set_by or {})
    warnings = model_warnings(nodes, configs)
    delivered = delivered_topics(nodes, configs)
    clock = _clock_spec(nodes, sections)
    record = _record_entries(head.get('record', []))
    bag = _bag_mode(head.get('bag', 'all'))
    figures = _figures(head.get('figures'))
    summary = _summary(head.get('summary'))
    startup = _positive(head, 'startup_timeout_s', DEFAULT_STARTUP_TIMEOUT_S)
    stall = _positive(head, 'stall_timeout_s', _default_stall_timeout_s(clock))
    as_run = dict(document)
    if effective_seed is not None:
        as_run[RESERVED_KEY] = {**head, 'seed': effective_seed}
    return Scenario(name=name, path=path, description=description, nodes=nodes, record=record,
                    figures=figures, seed=effective_seed, clock=clock, summary=summary,
                    recorder_params=sections.get(RECORDER_NAME, {}), startup_timeout_s=startup,
                    stall_timeout_s=stall, document=as_run, bag=bag,
                    recorder_declared=recorder_declared, warnings=warnings, delivered_topics=delivered)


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
            guess = nearest(str(key), allowed)
            hint = f"did you mean '{guess}'? " if guess else ''
            raise ScenarioError(f"{where}.{key}: unknown key ({hint}allowed: {', '.join(allowed)})")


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
            guess = nearest(str(key), known)
            hint = f"did you mean '{guess}'? " if guess else ''
            raise ScenarioError(f"{key}: section for an undeclared node ({hint}declared in "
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
    module = _node_module(package, executable, where)
    cls = getattr(module, 'NODE_CLASS', None)
    if cls is None:
        raise ScenarioError(f"{where}: module '{module.__name__}' defines no NODE_CLASS, so it "
                            'cannot run --in-process')
    return cls


def parameters_function(package: str, executable: str, where: str = 'node'):
    """The ``declare_parameters(node)`` of the module behind a console script: declares and
    validates every parameter the node declares at start-up (docs/architecture.md); None for an
    executable that is not a Python console script or whose module has none (then its
    parameters are not checked before the run)."""
    try:
        module = _node_module(package, executable, where)
    except _NotPython:
        return None
    return getattr(module, 'declare_parameters', None)


def node_function(package: str, executable: str, function: str, where: str = 'node'):
    """The module-level ``function`` of the module behind a console script, or None."""
    try:
        module = _node_module(package, executable, where)
    except _NotPython:
        return None
    return getattr(module, function, None)


def model_warnings(nodes: tuple[NodeSpec, ...], configs: dict[str, Any]) -> tuple[str, ...]:
    """Where a node's onboard model disagrees with the truth another node simulates.

    A node module may define ``truth_models(config)`` (a plant: what it simulates) and/or
    ``onboard_models(config)`` (flight software: what it believes), each from its own
    ``declare_parameters`` result, as {key: value} (e.g. ``'propulsion/servicer'``: a Propulsion).
    Every onboard value whose key some node simulates is compared with that truth. A difference is
    a warning, not an error: a deliberately wrong onboard model is a legitimate study (how guidance
    copes with a spacecraft weaker than it believes, or plans conservatively), so ``check`` passes
    it, says what differs, and the run lists it in results.json's warnings."""
    truths: dict[str, tuple[str, Any]] = {}
    for name, models in _hook_results(nodes, configs, 'truth_models'):
        for key, value in models.items():
            truths.setdefault(key, (name, value))
    beliefs = [(name, key, value) for name, models in _hook_results(nodes, configs, 'onboard_models')
               for key, value in models.items()]
    warnings = []
    for name, key, value in beliefs:
        if key in truths and truths[key][1] != value:
            owner, truth = truths[key]
            warnings.append(f"{name}'s onboard model {key} differs from {owner}'s: {_difference(value, truth)} "
                            '(a deliberate study? else give both one YAML anchor)')
    return tuple(warnings)


def delivered_topics(nodes: tuple[NodeSpec, ...], configs: dict[str, Any]) -> tuple[str, ...]:
    """The topics whose delivery a node of the graph waits for (``wait_for_all_acked``), sorted.

    A node module may define ``delivered_topics(config)`` (from its ``declare_parameters``
    result): the fully qualified topics it publishes with ``gnc_sim.lockstep.publish_delivered``
    (the mission manager's phase, guidance's commands to its servicer). The run's Fast DDS profile
    gives their writers a fast heartbeat (gnc_sim.fastdds_profile), whatever the spacecraft's name."""
    return tuple(sorted({topic for _, topics in _hook_results(nodes, configs, 'delivered_topics')
                         for topic in topics}))


def _hook_results(nodes: tuple[NodeSpec, ...], configs: dict[str, Any], hook: str) -> Iterator[tuple[str, Any]]:
    """(node name, ``hook(config)``) for each node whose module defines the module-level function
    ``hook`` (``truth_models``, ``onboard_models``, ``delivered_topics``), in the nodes' order."""
    for node in nodes:
        if node.name not in configs:
            continue
        function = node_function(node.package, node.executable, hook, f'{RESERVED_KEY}.nodes.{node.name}')
        if function is not None:
            yield node.name, function(configs[node.name])


def _difference(onboard: Any, truth: Any) -> str:
    import dataclasses
    if dataclasses.is_dataclass(onboard) and type(onboard) is type(truth):
        parts = [f'{f.name} {getattr(onboard, f.name)!r} against {getattr(truth, f.name)!r}'
                 for f in dataclasses.fields(onboard) if getattr(onboard, f.name) != getattr(truth, f.name)]
        return ', '.join(parts)
    return f'{onboard!r} against {truth!r}'


class _NotPython(ScenarioError):
    """The executable is not a console script of a Python distribution."""


def _node_module(package: str, executable: str, where: str):
    try:
        points = importlib.metadata.distribution(package).entry_points
    except importlib.metadata.PackageNotFoundError:
        raise _NotPython(f"{where}: package '{package}' has no Python distribution, so it "
                         'cannot run --in-process') from None
    point = next((p for p in points if p.group == 'console_scripts' and p.name == executable),
                 None)
    if point is None:
        raise _NotPython(f"{where}.executable: '{executable}' is not a console_scripts entry "
                         f"point of '{package}', so it cannot run --in-process")
    module_name = point.value.split(':')[0]
    try:
        module = importlib.import_module(module_name)
    except Exception as exc:  # noqa: BLE001 - any import failure is the scenario's problem
        raise ScenarioError(f"{where}: cannot import '{module_name}': {exc}") from None
    return module


def _check_node_parameters(document: dict, nodes: tuple[NodeSpec, ...], sections: dict[str, dict],
                           seed: int | None, set_by: dict[tuple[str, str], str]
                           ) -> tuple[tuple[NodeSpec, ...], frozenset[str] | None, dict[str, Any]]:
    """Run each node's own parameter declaration and validation offline, as it runs at start-up
    (gnc_sim.offline_params), and refuse the names it does not declare; -> the nodes with their
    declared names, the recorder's, and node name -> what its declare_parameters returned."""
    from dataclasses import replace
    from gnc_sim.lockstep import participant_parameters
    checked = []
    configs: dict[str, Any] = {}
    for node in nodes:
        function = parameters_function(node.package, node.executable, f'{RESERVED_KEY}.nodes.{node.name}')
        declared = _declared_by(function, node.name, node.executable, node.params, seed, configs)
        _refuse_unknown(node.name, node.executable, _own_section(document, node.name), declared, set_by)
        checked.append(replace(node, declared=declared))
    clock_section = next((sections.get(n.name, {}) for n in nodes
                          if (n.package, n.executable) == (CLOCK_PACKAGE, CLOCK_EXECUTABLE)), {})
    lockstep_mode = clock_section.get('mode', 'lockstep') == 'lockstep'
    recorder = _declared_by(participant_parameters if lockstep_mode else (lambda _node: None),
                            RECORDER_NAME, 'the orchestrator\'s recorder',
                            sections.get(RECORDER_NAME, {}), seed)
    _refuse_unknown(RECORDER_NAME, "the orchestrator's recorder", _own_section(document, RECORDER_NAME),
                    recorder, set_by)
    everyone = [n.declared for n in checked] + [recorder]
    if all(d is not None for d in everyone):
        shared = flatten(_own_section(document, WILDCARD_SECTION))
        known = frozenset().union(*everyone)
        for name in sorted(shared):
            if name not in known:
                guess = nearest(name, known)
                hint = f"; did you mean '{guess}'?" if guess else ''
                raise ScenarioError(f"{WILDCARD_SECTION}.ros__parameters.{name}: unknown parameter "
                                    f"'{name}': no node of the scenario declares it{hint}")
    return tuple(checked), recorder, configs


def _own_section(document: dict, name: str) -> dict:
    section = document.get(name)
    params = section.get('ros__parameters') if isinstance(section, dict) else None
    return params if isinstance(params, dict) else {}


def _declared_by(function, name: str, executable: str, params: dict,
                 seed: int | None, results: dict[str, Any] | None = None) -> frozenset[str] | None:
    """Names ``function`` (a module's declare_parameters) declares for ``params``; ScenarioError
    for what it refuses, keyed as ``<node>.ros__parameters.<parameter>``; ``results[name]``: what
    the function returned."""
    from gnc_sim.offline_params import RCLPY_PARAMETERS, OfflineParameters
    if function is None:
        return None
    given = dict(params)
    if seed is not None:
        given['seed'] = seed
    offline = OfflineParameters(given, name=name)
    try:
        result = function(offline)
    except ValueError as exc:
        parameter = getattr(exc, 'parameter', None)
        if parameter is None:
            raise ScenarioError(f'{name}.ros__parameters: {executable} refuses its parameters: {exc}') from None
        problem = str(exc)
        prefix = f"parameter '{parameter}': "
        problem = problem[len(prefix):] if problem.startswith(prefix) else problem
        raise ScenarioError(f'{name}.ros__parameters.{parameter}: {problem}') from None
    if results is not None:
        results[name] = result
    return frozenset(offline.declared) | RCLPY_PARAMETERS


def _refuse_unknown(name: str, executable: str, own: dict, declared: frozenset[str] | None,
                    set_by: dict[tuple[str, str], str]) -> None:
    from gnc_sim.offline_params import unknown_parameter
    if declared is None:
        return
    for parameter in sorted(flatten(own)):
        if parameter not in declared:
            message = unknown_parameter(parameter, name, executable, declared)
            text = set_by.get((name, parameter))
            where = f'--set {text!r}' if text is not None else f'{name}.ros__parameters.{parameter}'
            raise ScenarioError(f'{where}: {message}')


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
    # (mode, times, steps and timeouts were checked by the clock's own arithmetic:
    # _check_node_parameters ran gnc_sim.clock.node.declare_parameters offline)
    participants = tuple(values.pop('participants'))
    renamed = _check_participants(participants, values['mode'], nodes, sections, where)
    if values['mode'] == 'lockstep':
        _check_periods(nodes, sections, values['step_s'], values['start_s'])
    given = tuple(values.pop('ack_senders'))
    ack_senders = given if given else tuple(f'{p}={renamed[p]}' for p in participants
                                            if renamed.get(p, p) != p)
    return ClockSpec(node=clock.name, participants=participants, ack_senders=ack_senders,
                     **values)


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


def _check_participants(participants: tuple[str, ...], mode: str, nodes, sections,
                        where: str) -> dict[str, str]:
    """Check the clock's participants; -> participant name -> the node acknowledging as it."""
    if mode != 'lockstep':
        return {}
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
    return renamed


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
        guess = nearest(value, BAG_MODES) if isinstance(value, str) else None
        hint = f"; did you mean '{guess}'?" if guess else ''
        raise ScenarioError(f"{RESERVED_KEY}.bag: must be one of {', '.join(BAG_MODES)} (all: every "
                            'topic of the graph; recorded: the topics of scenario.record; none: no '
                            f'bag), got {value!r}{hint}')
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
