"""YAML text -> message fields, as ``ros2 topic pub`` and ``ros2 service call`` take them.

rosidl_runtime_py (ros2cli's ``set_message_fields``) is not installable here, so this module
fills a message from nested dicts itself, through the introspection every generated class
carries (``get_fields_and_field_types``). Numbers are converted the way YAML users expect
(``x: 1`` fills a float64), anything else must already have the field's type: the rosidl
setters check it, and their complaint is reported with the field's dotted path.
"""

from __future__ import annotations

import re
from typing import Any, Callable

import yaml

from gnc_ros2cli.errors import CliError

FLOAT_TYPES = {'float', 'double', 'long double'}
# Integer field type -> (min, max): the C side raises a bare OverflowError outside it.
INT_TYPES = {f'{sign}int{bits}': ((0, 2 ** bits - 1) if sign else (-2 ** (bits - 1),
                                                                    2 ** (bits - 1) - 1))
             for sign in ('', 'u') for bits in (8, 16, 32, 64)}
STRING_TYPES = {'string', 'wstring'}
# 'sequence<double, 3>' (at most 3), 'sequence<double>', 'double[3]' (exactly 3): element, size.
_CONTAINER = re.compile(r'^sequence<(?P<seq>[^,>]+)(,\s*(?P<max>\d+))?>$|'
                        r'^(?P<arr>[^\[]+)\[(?P<fixed>\d+)\]$')
_BOUNDED_STRING = re.compile(r'^(w?string)<=(\d+)$')


class FieldError(ValueError):
    """A value that cannot fill a field; ``path`` is the dotted field name."""

    def __init__(self, path: str, problem: str) -> None:
        super().__init__(f"field '{path}': {problem}")


def parse_yaml_dict(text: str) -> dict:
    """The VALUES argument as a dict ('' and '{}' are empty); CliError otherwise."""
    try:
        value = yaml.safe_load(text)
    except yaml.YAMLError as error:
        raise CliError(f'The passed value is not valid YAML: {one_line(error)}') from None
    if value is None:
        return {}
    if not isinstance(value, dict):
        raise CliError('The passed value needs to be a dictionary in YAML format '
                       f"(e.g. '{{a: 1, b: 2}}'), got: {text!r}")
    return value


def one_line(error: Exception) -> str:
    return ' '.join(str(error).split())


def element_type(field_type: str) -> tuple[str, tuple[str, int] | None]:
    """('double', ('exactly', 3)) for 'double[3]', ('double', ('at most', None)) for
    'sequence<double>', ('double', None) for 'double' (not a container)."""
    match = _CONTAINER.match(field_type)
    if not match:
        return field_type, None
    if match.group('arr'):
        return match.group('arr').strip(), ('exactly', int(match.group('fixed')))
    bound = match.group('max')
    return match.group('seq').strip(), ('at most', int(bound) if bound else None)


def check_size(path: str, size: tuple[str, int | None], value: list) -> None:
    """FieldError when a list does not fit: the fixed-size bool/string setters do not check."""
    rule, n = size
    if n is not None and (len(value) != n if rule == 'exactly' else len(value) > n):
        raise FieldError(path, f'expected {rule} {n} elements, got {len(value)}')


def base_type(name: str) -> str:
    bounded = _BOUNDED_STRING.match(name)
    return bounded.group(1) if bounded else name


def message_type_of(name: str):
    """Class of a nested field type 'pkg/Name' (as get_fields_and_field_types spells it)."""
    from gnc_sim import msgconv
    return msgconv.import_message_type(name)


def scalar(path: str, type_name: str, value: Any) -> Any:
    """``value`` converted for a primitive field of ``type_name``; FieldError if it cannot be."""
    kind = base_type(type_name)
    if kind in FLOAT_TYPES:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise FieldError(path, f'expected a number, got {value!r}')
        return float(value)
    if kind in INT_TYPES:
        if isinstance(value, bool) or not isinstance(value, int):
            raise FieldError(path, f'expected an integer, got {value!r}')
        low, high = INT_TYPES[kind]
        if not low <= value <= high:
            raise FieldError(path, f'{value} is out of the range of {kind} ({low}..{high})')
        return value
    if kind == 'boolean':
        if not isinstance(value, bool):
            raise FieldError(path, f'expected true or false, got {value!r}')
        return value
    if kind in STRING_TYPES:
        if isinstance(value, (dict, list)):
            raise FieldError(path, f'expected a string, got {value!r}')
        text = value if isinstance(value, str) else str(value)   # `data: 3` means '3'
        bound = _BOUNDED_STRING.match(type_name)
        if bound and len(text) > int(bound.group(2)):   # else a bare error when it is sent
            raise FieldError(path, f'{type_name} takes at most {bound.group(2)} characters')
        return text
    return value                                           # octet, char: the setter checks


def field_value(path: str, type_name: str, value: Any, now: Callable | None) -> Any:
    """The Python value to assign to a field of ``type_name`` from YAML ``value``."""
    element, size = element_type(type_name)
    if size is not None:
        if not isinstance(value, list):
            raise FieldError(path, f'expected a list, got {value!r}')
        check_size(path, size, value)
        return [field_value(f'{path}.{i}', element, v, now) for i, v in enumerate(value)]
    if '/' in element:
        cls = message_type_of(element)
        msg = cls()
        fill(msg, value, now, path)
        return msg
    return scalar(path, element, value)


def fill(msg, values: Any, now: Callable | None = None, prefix: str = '') -> None:
    """Set ``msg``'s fields from nested dicts; FieldError naming the first bad field.

    As ros2cli does, a ``std_msgs/Header`` given as ``auto`` gets the stamp ``now()`` and a
    ``builtin_interfaces/Time`` given as ``now`` gets ``now()`` (the CLI node's clock).
    """
    special = stamp_keyword(msg, values, now)
    if special is not None:
        values = special
    if not isinstance(values, dict):
        raise FieldError(prefix or '.', f'expected a dictionary of fields, got {values!r}')
    types = type(msg).get_fields_and_field_types()
    for name, value in values.items():
        path = f'{prefix}.{name}' if prefix else str(name)
        if name not in types:
            raise FieldError(path, f"{type(msg).__name__} has no field '{name}' (fields: "
                                   f"{', '.join(types)})")
        converted = field_value(path, types[name], value, now)
        try:
            setattr(msg, name, converted)
        except (AssertionError, TypeError, ValueError) as error:
            raise FieldError(path, one_line(error) or f'invalid value {value!r}') from None


def stamp_keyword(msg, value: Any, now: Callable | None) -> dict | None:
    """Fields for the 'auto' Header and 'now' Time keywords; None when ``value`` is neither."""
    if now is None or not isinstance(value, str):
        return None
    kind = f'{type(msg).__module__.split(".")[0]}/{type(msg).__name__}'
    stamp = now() if value in ('auto', 'now') else None
    if kind == 'std_msgs/Header' and value == 'auto':
        return {'stamp': {'sec': stamp.sec, 'nanosec': stamp.nanosec}}
    if kind == 'builtin_interfaces/Time' and value == 'now':
        return {'sec': stamp.sec, 'nanosec': stamp.nanosec}
    return None


def filled(cls, text: str, now: Callable | None = None):
    """A ``cls`` instance filled from the VALUES text; CliError for bad YAML or fields."""
    msg = cls()
    try:
        fill(msg, parse_yaml_dict(text), now)
    except FieldError as error:
        raise CliError(f'Failed to populate field: {error}') from None
    return msg
