"""Generic conversions of rosidl-generated messages: to plain data, YAML text and flat CSV rows.

Works on any message class through the rosidl introspection every generated Python class
carries (``get_fields_and_field_types``), so the recorder and ``ros2 topic echo`` need no
per-type code. No rclpy import: a message instance is all it needs.
"""

from __future__ import annotations

import importlib
import math
from typing import Any, Callable, Iterator

import numpy as np


def is_message(value: Any) -> bool:
    """True for an instance of a rosidl-generated message class."""
    return hasattr(type(value), 'get_fields_and_field_types')


def message_fields(msg: Any) -> list[str]:
    return list(type(msg).get_fields_and_field_types().keys())


def to_plain(value: Any) -> Any:
    """Message -> nested dicts/lists of Python scalars, in field order."""
    if is_message(value):
        return {name: to_plain(getattr(value, name)) for name in message_fields(value)}
    if isinstance(value, (list, tuple, np.ndarray)) or type(value).__name__ == 'array':
        return [to_plain(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, bytes):
        return list(value)
    return value


def _yaml_scalar(value: Any) -> str:
    if isinstance(value, bool):
        return 'true' if value else 'false'
    if isinstance(value, float):
        if math.isnan(value):
            return '.nan'
        if math.isinf(value):
            return '.inf' if value > 0 else '-.inf'
        text = repr(value)
        # YAML 1.1 (PyYAML) reads '2e-05' as a string; '2.0e-05' is a float (as yaml.dump).
        return text.replace('e', '.0e', 1) if 'e' in text and '.' not in text else text
    if isinstance(value, str):
        if value == '' or value.strip() != value or any(c in value for c in ':#{}[],&*?|>!%@`\'"'):
            return "'" + value.replace("'", "''") + "'"
        return value
    return str(value)


def _yaml_lines(value: Any, indent: int) -> Iterator[str]:
    pad = '  ' * indent
    if isinstance(value, dict):
        for key, item in value.items():
            if isinstance(item, dict) and item:
                yield f'{pad}{key}:'
                yield from _yaml_lines(item, indent + 1)
            elif isinstance(item, list) and item and any(isinstance(v, dict) for v in item):
                yield f'{pad}{key}:'
                for element in item:
                    sub = list(_yaml_lines(element, indent + 1))
                    yield f'{pad}- {sub[0].lstrip()}'
                    yield from sub[1:]
            elif isinstance(item, list):
                if item:
                    yield f'{pad}{key}:'
                    for element in item:
                        yield f'{pad}- {_yaml_scalar(element)}'
                else:
                    yield f'{pad}{key}: []'
            else:
                yield f'{pad}{key}: {_yaml_scalar(item)}'
    else:
        yield f'{pad}{_yaml_scalar(value)}'


def to_yaml(msg: Any) -> str:
    """Message -> YAML block in the layout of the real ``ros2 topic echo`` (block style)."""
    return '\n'.join(_yaml_lines(to_plain(msg), 0)) + '\n'


def get_field(msg: Any, dotted: str) -> Any:
    """``msg`` field by dotted path (``header.stamp.sec``), as ``ros2 topic echo --field``."""
    value = msg
    for part in dotted.split('.'):
        if not part:
            continue
        if not is_message(value) or part not in message_fields(value):
            raise KeyError(f"field '{dotted}': no '{part}' in {type(value).__name__}")
        value = getattr(value, part)
    return value


def flatten(msg: Any, prefix: str = '') -> dict[str, Any]:
    """Message -> ordered {'header.stamp.sec': 3, 'position_eci_m.x': 7e6, ...} for one CSV row.

    Fixed-size and bounded arrays get one column per element (``saturated.0``); a string is one
    column.
    """
    row: dict[str, Any] = {}
    for key, value in to_plain(msg).items() if is_message(msg) else []:
        _flatten_into(row, f'{prefix}{key}', value)
    return row


def _flatten_into(row: dict[str, Any], key: str, value: Any) -> None:
    if isinstance(value, dict):
        for sub, item in value.items():
            _flatten_into(row, f'{key}.{sub}', item)
    elif isinstance(value, list):
        for index, item in enumerate(value):
            _flatten_into(row, f'{key}.{index}', item)
    else:
        row[key] = value


# Field types the compiled flattener reads directly: rosidl gives Python scalars for them (numpy
# scalars inside fixed-size numeric arrays, hence the cast there, as ``to_plain``'s ``.item()``).
_NUMERIC_CASTS = {'float': 'float', 'double': 'float', 'int8': 'int', 'uint8': 'int', 'int16': 'int',
                  'uint16': 'int', 'int32': 'int', 'uint32': 'int', 'int64': 'int', 'uint64': 'int'}
_PLAIN_SCALARS = {'boolean', 'string', 'wstring'}


def _columns(msg_type, expr: str, key: str, out: list[tuple[str, str]],
             bases: dict[str, str] | None = None) -> bool:
    """Append (column, Python expression) for every leaf of ``msg_type`` reached by ``expr``, in
    ``flatten``'s order (``bases``: column -> its field type); False for a type it does not cover
    (sequences, octet/char fields)."""
    for name, type_name in msg_type.get_fields_and_field_types().items():
        base, _, size = type_name.partition('[')
        count = int(size[:-1]) if size else None
        if size and not size[:-1].isdigit() or base.startswith('sequence'):
            return False                      # variable length: the columns depend on the message
        elements = [(f'{expr}.{name}', f'{key}{name}')] if count is None else \
            [(f'{expr}.{name}[{i}]', f'{key}{name}.{i}') for i in range(count)]
        for element_expr, column in elements:
            if base in _NUMERIC_CASTS:
                out.append((column, f'{_NUMERIC_CASTS[base]}({element_expr})' if count else element_expr))
            elif base in _PLAIN_SCALARS:
                out.append((column, element_expr))
            elif '/' in base:
                if not _columns(import_message_type(base), element_expr, f'{column}.', out, bases):
                    return False
                continue
            else:
                return False
            if bases is not None:
                bases[column] = base
    return True


def flattener(msg_type) -> Callable[[Any], dict[str, Any]]:
    """``flatten`` for messages of ``msg_type``, compiled once for the type: one generated function
    building the row as a dict literal of attribute reads (the recorder's per-message cost; the
    generic walk introspects every field of every message). Types with variable-length fields
    get the generic ``flatten``."""
    columns: list[tuple[str, str]] = []
    if not _columns(msg_type, 'msg', '', columns):
        return flatten
    source = 'def read(msg):\n    return {' + ', '.join(f'{c!r}: {e}' for c, e in columns) + '}\n'
    namespace: dict[str, Any] = {'float': float, 'int': int}
    exec(compile(source, f'<flattener {msg_type.__name__}>', 'exec'), namespace)  # noqa: S102
    return namespace['read']


def _from_text(text: str) -> Any:
    """A CSV cell of a column of unknown type: int, float, bool or the string."""
    if text in ('True', 'False'):
        return text == 'True'
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def row_reader(msg_type) -> Callable[[dict[str, str]], dict[str, Any]]:
    """The inverse of :func:`flattener` on a CSV row of strings: each column back to its field's
    Python type (``repr`` of a float and ``str`` of an int read back exactly, booleans as
    ``True``/``False``), so a row read from the file equals the row that was written. Types with
    variable-length fields read each cell as int, float, bool or string."""
    columns: list[tuple[str, str]] = []
    bases: dict[str, str] = {}
    if not _columns(msg_type, 'msg', '', columns, bases):
        return lambda row: {k: _from_text(v) for k, v in row.items()}
    casts = {c: (float if _NUMERIC_CASTS.get(b) == 'float' else int if b in _NUMERIC_CASTS
                 else (lambda v: v == 'True') if b == 'boolean' else str) for c, b in bases.items()}
    return lambda row: {k: casts[k](v) if k in casts else _from_text(v) for k, v in row.items()}


def stamp_ns(msg: Any) -> int:
    """Integer nanoseconds of ``msg.header.stamp`` (or of a ``builtin_interfaces/Time``)."""
    stamp = msg.header.stamp if hasattr(msg, 'header') else msg
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def time_msg_from_ns(t_ns: int):
    """``builtin_interfaces/Time`` for integer nanoseconds (exact, no float on the way)."""
    from builtin_interfaces.msg import Time
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return Time(sec=sec, nanosec=nanosec)


def import_message_type(type_name: str):
    """'gnc_msgs/msg/OrbitState' or 'gnc_msgs/OrbitState' -> the generated class."""
    parts = type_name.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f"'{type_name}' is not a message type name like 'pkg/msg/Type'")
    module = importlib.import_module(f'{parts[0]}.{parts[1]}')
    try:
        return getattr(module, parts[2])
    except AttributeError:
        raise ValueError(f"package '{parts[0]}' has no {parts[1]} '{parts[2]}'") from None
