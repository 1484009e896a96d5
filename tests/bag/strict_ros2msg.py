"""A strict reader of ``ros2msg`` schemas and CDR payloads, written for the tests.

Strict where rosbags and mcap_ros2 are lenient, in the ways Foxglove's ``@foxglove/rosmsg``
(``ros2: true``) is: a field's complex type must resolve to exactly one definition by the name
the field wrote (``std_msgs/Header``), or, unqualified, by the name in the package of the
definition holding the field (``Pose`` in geometry_msgs -> ``geometry_msgs/Pose``); a
``MSG:`` line must follow every separator; no name may be defined twice. A payload must decode
to its end (but for at most 3 bytes of padding), strings must end in NUL, bools be 0 or 1.
"""

from __future__ import annotations

import dataclasses
import re
import struct
from dataclasses import dataclass
from typing import Any

_SIZES = {
    "bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
    "int32": 4, "uint32": 4, "float32": 4, "int64": 8, "uint64": 8, "float64": 8,
}
_CODES = {
    "bool": "B", "byte": "B", "char": "B", "int8": "b", "uint8": "B", "int16": "h",
    "uint16": "H", "int32": "i", "uint32": "I", "float32": "f", "int64": "q", "uint64": "Q",
    "float64": "d",
}
_SEPARATOR = re.compile(r"^={80}$")
_FIELD = re.compile(
    r"^(?P<type>[A-Za-z][\w/]*)(?:<=(?P<sbound>\d+))?(?P<array>\[(?:<=)?\d*\])?\s+"
    r"(?P<name>[a-z][a-z0-9_]*)(?P<rest>.*)$")
_CONSTANT = re.compile(r"^[A-Za-z][\w/]*(?:<=\d+)?\s+[A-Z][A-Z0-9_]*\s*=")


class StrictError(ValueError):
    pass


@dataclass(frozen=True)
class Field:
    name: str
    type: str
    """A primitive, ``string``/``wstring``, or a resolved definition name."""
    array: str | None
    """None, ``[]``, ``[N]`` or ``[<=N]``."""


def parse_schema(schema_name: str, text: str) -> tuple[str, dict[str, list[Field]]]:
    """(root name, definitions by name) of a ``ros2msg`` schema; raises StrictError."""
    sections: list[tuple[str, list[str]]] = []
    lines = text.split("\n")
    current: list[str] = []
    name = schema_name
    i = 0
    while i < len(lines):
        line = lines[i]
        if _SEPARATOR.match(line):
            sections.append((name, current))
            if i + 1 >= len(lines) or not lines[i + 1].startswith("MSG: "):
                raise StrictError(f"separator at line {i + 1} is not followed by 'MSG: <type>'")
            name = lines[i + 1][len("MSG: "):].strip()
            current = []
            i += 2
            continue
        current.append(line)
        i += 1
    sections.append((name, current))
    names = [n for n, _ in sections]
    for n in names:
        if names.count(n) != 1:
            raise StrictError(f"{n} is defined {names.count(n)} times")
    raw: dict[str, list[tuple[str, str, str | None]]] = {}
    for sec_name, sec_lines in sections:
        fields = []
        for line in sec_lines:
            body = line.strip()
            if not body or body.startswith("#") or _CONSTANT.match(body):
                continue
            m = _FIELD.match(body.split("#", 1)[0].strip())
            if m is None:
                raise StrictError(f"{sec_name}: cannot parse {line!r}")
            fields.append((m["name"], m["type"], m["array"]))
        raw[sec_name] = fields
    definitions: dict[str, list[Field]] = {}
    for sec_name, fields in raw.items():
        package = sec_name.split("/", 1)[0]
        out = []
        for fname, ftype, array in fields:
            if ftype in _SIZES or ftype in ("string", "wstring"):
                resolved = ftype
            else:
                resolved = ftype if "/" in ftype else f"{package}/{ftype}"
                found = sum(1 for n in raw if n == resolved)
                if found != 1:
                    raise StrictError(
                        f"Expected 1 top level type definition for '{resolved}' but found {found}")
            out.append(Field(fname, resolved, array))
        definitions[sec_name] = out
    return schema_name, definitions


class _Cursor:
    def __init__(self, data: bytes) -> None:
        if len(data) < 4 or data[0] != 0 or data[1] not in (0, 1):
            raise StrictError(f"bad CDR encapsulation header {data[:4]!r}")
        self.endian = "<" if data[1] == 1 else ">"
        self.data = data
        self.pos = 4

    def align(self, size: int) -> None:
        self.pos += (-(self.pos - 4)) % size  # padding: any bytes (Fast DDS leaves them as is)

    def take(self, code: str, size: int, count: int = 1) -> tuple[Any, ...]:
        self.align(size)
        end = self.pos + size * count
        if end > len(self.data):
            raise StrictError(f"payload ends at {len(self.data)}, needs {end}")
        values = struct.unpack_from(f"{self.endian}{count}{code}", self.data, self.pos)
        self.pos = end
        return values


def _primitive(cur: _Cursor, type_name: str, count: int) -> list[Any]:
    if type_name == "string":
        out = []
        for _ in range(count):
            (n,) = cur.take("I", 4)
            raw = cur.data[cur.pos:cur.pos + n]
            if n == 0 or len(raw) != n or raw[-1] != 0:
                raise StrictError(f"bad string of length {n} at {cur.pos}")
            out.append(raw[:-1].decode("utf-8"))
            cur.pos += n
        return out
    if type_name == "wstring":
        raise StrictError("wstring is not used by the project's types")
    values = list(cur.take(_CODES[type_name], _SIZES[type_name], count)) if count else []
    if type_name == "bool":
        if any(v not in (0, 1) for v in values):
            raise StrictError(f"bool not 0 or 1: {values}")
        values = [bool(v) for v in values]
    return values


def _decode(cur: _Cursor, definitions: dict[str, list[Field]], type_name: str) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for f in definitions[type_name]:
        if f.array is None:
            count, many = 1, False
        elif f.array in ("[]",) or f.array.startswith("[<="):
            (count,) = cur.take("I", 4)
            many = True
            if f.array.startswith("[<=") and count > int(f.array[3:-1]):
                raise StrictError(f"{f.name}: {count} elements, bound {f.array}")
        else:
            count, many = int(f.array[1:-1]), True
        if f.type in definitions:
            values: list[Any] = [_decode(cur, definitions, f.type) for _ in range(count)]
        else:
            values = _primitive(cur, f.type, count)
        out[f.name] = values if many else values[0]
    return out


def decode(root: str, definitions: dict[str, list[Field]], data: bytes) -> dict[str, Any]:
    """The message as nested dicts and lists; raises StrictError."""
    cur = _Cursor(data)
    value = _decode(cur, definitions, root)
    left = len(data) - cur.pos
    if left > 3:
        raise StrictError(f"{left} byte(s) left after decoding {root}")
    return value


def plain(obj: Any) -> Any:
    """A decoded message of mcap_ros2 or rosbags as the nested dicts :func:`decode` returns."""
    if isinstance(obj, (bool, int, float, str)):
        return obj
    if isinstance(obj, (bytes, bytearray)):
        return list(obj)
    if isinstance(obj, (list, tuple)):
        return [plain(v) for v in obj]
    if hasattr(obj, "tolist"):  # numpy arrays (rosbags)
        return plain(obj.tolist())
    if dataclasses.is_dataclass(obj):  # rosbags: constants (upper case) and __msgtype__ too
        return {f.name: plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)
                if not f.name.isupper() and not f.name.startswith("__")}
    names = getattr(obj, "__slots__", None)
    if names is None:
        names = [k for k in vars(obj) if not k.startswith("_")]
    return {n: plain(getattr(obj, n)) for n in names if n != "__msgtype__"}
