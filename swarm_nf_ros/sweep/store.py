"""A sweep's folder: one file per finished cell, and one manifest per SPEC.

``DIR/cells/<digest>.json`` holds a cell's run and its key: the fully resolved scenario (its
seed in ``experiment.seed``) and the code identity (:mod:`swarm_nf_ros.sweep.version`). The
digest is the key's SHA-256, so a cell is found again by what it is, whichever SPEC or variant
names it. ``DIR/specs/<name>.json`` lists a SPEC's cells with their digests and states, and the
results each cell superseded and why. Every file is written atomically by the driver alone.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from swarm_nf_ros.config import to_mapping
from swarm_nf_ros.errors import SwarmNfError, describe_os_error
from swarm_nf_ros.results import RunRecord
from swarm_nf_ros.sweep.spec import Cell, SweepSpec

__all__ = ["CellEntry", "CellStore", "Manifest", "SweepDirError", "cell_key", "key_digest"]

FORMAT = 1
State = Literal["pending", "done", "failed"]


class SweepDirError(SwarmNfError):
    """A sweep folder that cannot be written or read."""


def cell_key(cell: Cell, code: Mapping[str, Any]) -> dict[str, Any]:
    """What a cell's result depends on: its resolved scenario, its seed and the code."""
    return {"config": to_mapping(cell.config), "seed": cell.seed, "code": dict(code)}


def key_digest(key: Mapping[str, Any]) -> str:
    text = json.dumps(key, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


def write_json(path: Path, data: Any) -> None:
    """``data`` as JSON at ``path``, atomically (a reader never sees half a file)."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    except OSError as exc:
        raise SweepDirError(f"{path.parent}: cannot write ({describe_os_error(exc)})") from None
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            json.dump(data, fh, separators=(",", ":"))
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        Path(tmp).unlink(missing_ok=True)
        raise SweepDirError(f"{path}: cannot write ({describe_os_error(exc)})") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _read_json(path: Path) -> Any:
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise SweepDirError(f"{path}: cannot read ({describe_os_error(exc)})") from None
    except (json.JSONDecodeError, UnicodeDecodeError):
        raise SweepDirError(f"{path}: not a sweep file (invalid JSON)") from None


class CellStore:
    """``DIR/cells/``: a finished cell's file by its key's digest."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self.cells = root / "cells"

    def path(self, digest: str) -> Path:
        return self.cells / f"{digest}.json"

    def get(self, digest: str) -> dict[str, Any] | None:
        """The cell file of ``digest``; None if there is none, or it is not a whole one (a
        file that does not read as one is run again, not trusted)."""
        try:
            data = _read_json(self.path(digest))
        except SweepDirError:
            return None
        if not isinstance(data, dict) or data.get("digest") != digest:
            return None
        if not isinstance(data.get("key"), dict) or key_digest(data["key"]) != digest:
            return None
        if not isinstance(data.get("run"), dict):
            return None
        return data

    def put(self, digest: str, key: Mapping[str, Any], run: RunRecord,
            worker: Mapping[str, Any], commit: str | None) -> None:
        write_json(self.path(digest), {"format": FORMAT, "digest": digest, "key": dict(key),
                                       "run": run, "worker": dict(worker), "commit": commit})


@dataclass
class CellEntry:
    """A SPEC's cell in its manifest."""

    label: str
    variant: str
    scenario: str
    seed: int
    digest: str
    state: State = "pending"
    error: str | None = None
    superseded: list[str] = field(default_factory=list)
    """Why an earlier result of this cell was not reused ("configuration changed: ...")."""

    def to_json(self) -> dict[str, Any]:
        return {"label": self.label, "variant": self.variant, "scenario": self.scenario,
                "seed": self.seed, "digest": self.digest, "state": self.state,
                "error": self.error, "superseded": self.superseded}


class Manifest:
    """``DIR/specs/<name>.json``: the SPEC's text and every cell's digest and state."""

    def __init__(self, root: Path, spec: SweepSpec, entries: list[CellEntry]) -> None:
        self.path = root / "specs" / f"{spec.name}.json"
        self.spec = spec
        self.entries = entries
        try:
            self._text = spec.path.read_text(encoding="utf-8")
        except OSError as exc:
            raise SweepDirError(f"{spec.path}: cannot read ({describe_os_error(exc)})") from None

    def __iter__(self) -> Iterator[CellEntry]:
        return iter(self.entries)

    def write(self) -> None:
        write_json(self.path, {
            "format": FORMAT,
            "name": self.spec.name,
            "spec_path": str(self.spec.path),
            "spec": self._text,
            "rows": [r.label for r in self.spec.rows],
            "controls": [[row.label, control.label] for row, control in self.spec.controls],
            "seed_groups": [list(g) for g in self.spec.seed_groups],
            "block": self.spec.block,
            "figures": list(self.spec.figures),
            "cells": [e.to_json() for e in self.entries],
        })

    @staticmethod
    def previous(root: Path, name: str) -> dict[tuple[str, str, int], dict[str, Any]]:
        """The cells an earlier sweep of SPEC ``name`` into ``root`` listed, by (variant,
        scenario, seed)."""
        data = _read_json(root / "specs" / f"{name}.json")
        if not isinstance(data, dict) or not isinstance(data.get("cells"), list):
            return {}
        return {(c["variant"], c["scenario"], c["seed"]): c for c in data["cells"]
                if isinstance(c, dict) and {"variant", "scenario", "seed"} <= c.keys()}


def read_manifests(root: Path) -> list[dict[str, Any]]:
    """Every manifest of the sweep folder ``root``, by SPEC name."""
    folder = root / "specs"
    if not folder.is_dir():
        raise SweepDirError(f"{root}: not a sweep folder (no specs/; run swarm-nf sweep SPEC "
                            f"--out {root} first)")
    out = []
    for path in sorted(folder.glob("*.json")):
        data = _read_json(path)
        if not isinstance(data, dict) or not isinstance(data.get("cells"), list):
            raise SweepDirError(f"{path}: not a sweep manifest")
        out.append(data)
    if not out:
        raise SweepDirError(f"{root}: no SPEC has been swept into it (specs/ is empty)")
    return out


def what_changed(old: Mapping[str, Any], new: Mapping[str, Any]) -> str:
    """Why the result keyed ``old`` does not stand for the cell keyed ``new``."""
    if old.get("code") != new.get("code"):
        before, after = old.get("code") or {}, new.get("code") or {}
        parts = [f"{k} {_brief(before.get(k))} -> {_brief(after.get(k))}"
                 for k in sorted(set(before) | set(after)) if before.get(k) != after.get(k)]
        return "code changed: " + ", ".join(parts)
    changes = _diff(old.get("config"), new.get("config"), "")
    return "configuration changed: " + (", ".join(changes[:4]) or "(its key)") + (
        f" and {len(changes) - 4} more" if len(changes) > 4 else "")


def _brief(value: Any) -> str:
    if isinstance(value, str) and len(value) == 64:
        return value[:12]
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_brief(v)}" for k, v in sorted(value.items())) + "}"
    return str(value)


def _diff(a: Any, b: Any, where: str) -> list[str]:
    if isinstance(a, dict) and isinstance(b, dict):
        out = []
        for k in sorted(set(a) | set(b)):
            out += _diff(a.get(k), b.get(k), f"{where}.{k}" if where else str(k))
        return out
    return [] if a == b else [f"{where} {a!r} -> {b!r}"]
