"""Message definitions and type hashes from the installed interface files, as rosbag2 stores them.

A schema's text is the type's ``.msg`` file followed by every type it depends on, recursively,
each after a line of 80 ``=`` and a line ``MSG: pkg/msg/Type`` (rosbag2's ``ros2msg`` encoding).
The type hash (``RIHS01_...``) is read from the ``.json`` type description installed beside it.
"""

from __future__ import annotations

import json
import os
import re
import sys
from functools import cache
from pathlib import Path

from swarm_nf_ros.errors import SwarmNfError

__all__ = ["definition_text", "find_interface_file", "type_hash"]

_PRIMITIVES = {
    "bool", "byte", "char", "float32", "float64", "int8", "uint8", "int16", "uint16", "int32",
    "uint32", "int64", "uint64", "string", "wstring",
}
_SEPARATOR = "=" * 80
_FIELD = re.compile(r"^\s*([A-Za-z_][\w/]*)(?:\[[^\]]*\]|<=\d+)*\s+\w+")


def _share_dirs() -> list[Path]:
    dirs = [Path(sys.prefix) / "share"]
    for prefix in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep):
        if prefix:
            dirs.append(Path(prefix) / "share")
    return dirs


def find_interface_file(type_name: str, suffix: str) -> Path:
    """The installed ``share/<pkg>/msg/<Type><suffix>`` of ``pkg/msg/Type``."""
    pkg, _, name = type_name.split("/")
    for share in _share_dirs():
        path = share / pkg / "msg" / f"{name}{suffix}"
        if path.is_file():
            return path
    raise SwarmNfError(f"{type_name}: no installed {suffix} file (looked in {_share_dirs()})")


def _dependencies(text: str, package: str) -> list[str]:
    deps = []
    for line in text.splitlines():
        match = _FIELD.match(line.split("#", 1)[0])  # constants are primitives: skipped below
        if match is None:
            continue
        base = re.sub(r"<=\d+$", "", match.group(1))
        if base in _PRIMITIVES:
            continue
        if base == "Header":
            deps.append("std_msgs/msg/Header")
        elif "/" in base:
            pkg, name = base.split("/")[0], base.split("/")[-1]
            deps.append(f"{pkg}/msg/{name}")
        else:
            deps.append(f"{package}/msg/{base}")
    return deps


@cache
def definition_text(type_name: str) -> str:
    """The complete ``ros2msg`` definition of ``pkg/msg/Type`` with every dependency."""
    root = find_interface_file(type_name, ".msg").read_text(encoding="utf-8")
    parts = [root.rstrip("\n")]
    seen = {type_name}
    queue = _dependencies(root, type_name.split("/")[0])
    while queue:
        dep = queue.pop(0)
        if dep in seen:
            continue
        seen.add(dep)
        text = find_interface_file(dep, ".msg").read_text(encoding="utf-8")
        parts.append(f"{_SEPARATOR}\nMSG: {dep}\n{text.rstrip(chr(10))}")
        queue.extend(_dependencies(text, dep.split("/")[0]))
    return "\n".join(parts) + "\n"


@cache
def type_hash(type_name: str) -> str:
    """The RIHS01 type description hash of ``pkg/msg/Type``."""
    data = json.loads(find_interface_file(type_name, ".json").read_text(encoding="utf-8"))
    for entry in data.get("type_hashes", []):
        if entry.get("type_name") == type_name:
            return str(entry["hash_string"])
    raise SwarmNfError(f"{type_name}: no type hash in its .json type description")
