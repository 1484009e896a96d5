"""Message definitions and type hashes from the installed interface files, as rosbag2 stores them.

One module builds the ``ros2msg`` schema text of every type the project records or serves; the
bag writer and any live bridge take it from here, so the two can never disagree.

The text is what rosbag2_cpp's ``LocalMessageDefinitionSource::get_full_text`` writes, byte for
byte (https://github.com/ros2/rosbag2, ``docs/message_definition_encoding.md``):

- first the root type's ``.msg`` file as installed, untouched (its last newline included);
- then, for each type a definition depends on, in sorted order and depth first (a type's own
  dependencies follow it before its next sibling), each type once: a newline, a line of 80
  ``=``, a line ``MSG: <name>``, and that type's ``.msg`` file;
- ``<name>`` is the type as the field that first pulled it in wrote it (``std_msgs/Header``,
  ``geometry_msgs/Point``), or, for a field naming a type of its own package without a package
  (``Pose[] poses`` in geometry_msgs), ``<package>/<Type>``. Only the root carries ``/msg/``.

Dependencies are found as rosbag2 finds them: by the regular expression
:data:`_MSG_FIELD_TYPE` over the whole file, skipping :data:`_PRIMITIVES` (the same list as
rosbag2's, which has no ``wstring``: a type with a ``wstring`` field fails here, where rosbag2
falls back to IDL; the project records no such type). Strict readers resolve a field's type by
exactly these names: Foxglove's ``@foxglove/rosmsg`` (``ros2: true``) fails on a dependency
named ``std_msgs/msg/Header`` for a field ``std_msgs/Header``.

The type hash (``RIHS01_...``) is read from the ``.json`` type description installed beside it.
"""

from __future__ import annotations

import json
import os
import re
import sys
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path

from swarm_nf_ros.errors import SwarmNfError

__all__ = [
    "SEPARATOR",
    "build_definition",
    "definition_text",
    "dependencies",
    "find_interface_file",
    "type_hash",
]

_PRIMITIVES = frozenset({
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string",
})
SEPARATOR = "=" * 80
_MSG_FIELD_TYPE = re.compile(r"(?:^|\n)\s*([a-zA-Z0-9_/]+)(?:\[[^\]]*\])?\s+", re.ASCII)
"""A field's type at the start of a line (``foo_msgs/Bar`` in ``foo_msgs/Bar[] bar``): the
expression rosbag2 matches (``^`` is the start of the file only, ``\\s`` spans newlines)."""
_ROS_NAME = r"[a-zA-Z][a-zA-Z0-9_]*"
_TYPE_NAME = re.compile(rf"^({_ROS_NAME})/(?:({_ROS_NAME})/)?({_ROS_NAME})$")
_MAX_DEPTH = 50
"""rosbag2's ``ROSBAG2_CPP_LOCAL_MESSAGE_DEFINITION_SOURCE_MAX_RECURSION_DEPTH``."""


def _share_dirs() -> list[Path]:
    dirs = [Path(sys.prefix) / "share"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share")
    return dirs


def find_interface_file(type_name: str, suffix: str,
                        shares: Sequence[Path] | None = None) -> Path:
    """The installed ``share/<pkg>/<ns>/<Type><suffix>`` of ``pkg/Type`` (namespace ``msg``)
    or ``pkg/ns/Type``."""
    match = _TYPE_NAME.match(type_name)
    if match is None:
        raise SwarmNfError(f"{type_name!r}: not a type name (pkg/Type or pkg/msg/Type)")
    pkg, namespace, name = match.group(1), match.group(2) or "msg", match.group(3)
    dirs = list(shares) if shares is not None else _share_dirs()
    for share in dirs:
        path = share / pkg / namespace / f"{name}{suffix}"
        if path.is_file():
            return path
    raise SwarmNfError(f"{type_name}: no installed {suffix} file (looked in "
                       f"{', '.join(str(d) for d in dirs)})")


def dependencies(text: str, package: str) -> list[str]:
    """The types a ``.msg`` text of ``package`` uses, as rosbag2 names them, sorted (byte order,
    as C++'s ``std::set<std::string>``), each once."""
    found = set()
    for match in _MSG_FIELD_TYPE.finditer(text):
        base = match.group(1)
        if base in _PRIMITIVES:
            continue
        found.add(base if "/" in base else f"{package}/{base}")
    return sorted(found, key=lambda name: name.encode())


def build_definition(root_type: str, read: Callable[[str], str]) -> str:
    """The ``ros2msg`` text of ``root_type``, reading each type's ``.msg`` file with ``read``
    (a type name as above -> the file's text)."""
    seen: set[str] = set()

    def package_of(type_name: str) -> str:
        return type_name.split("/", 1)[0]

    def append(type_name: str, depth: int) -> list[str]:
        if depth <= 0:
            raise SwarmNfError(f"{root_type}: its definition nests deeper than {_MAX_DEPTH}")
        text = read(type_name)
        parts = [text]
        for dep in dependencies(text, package_of(type_name)):
            if dep not in seen:
                seen.add(dep)
                parts.append(f"\n{SEPARATOR}\nMSG: {dep}\n")
                parts.extend(append(dep, depth - 1))
        return parts

    return "".join(append(root_type, _MAX_DEPTH))


def _read_installed(type_name: str) -> str:
    raw = find_interface_file(type_name, ".msg").read_bytes()
    return raw.decode("utf-8")


@cache
def definition_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``pkg/msg/Type`` from the installed files."""
    return build_definition(type_name, _read_installed)


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``pkg/msg/Type``."""
    data = json.loads(find_interface_file(type_name, ".json").read_text(encoding="utf-8"))
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return str(entry["hash_string"])
    raise SwarmNfError(f"{type_name}: no type hash in its .json type description")
