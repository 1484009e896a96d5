"""The code version a cell's result depends on, the same on the driver and on every worker.

It is the package's version, a SHA-256 over the sources a headless run executes, the compiled
modules' source hashes (``SOURCE_SHA256``, which :mod:`swarm_nf_ros._compiled` checks at import),
and numpy's and Python's versions. The git commit is recorded beside it, not in it: a commit that
changes only docs leaves every cell valid, and an uncommitted edit of the learner does not.
"""

from __future__ import annotations

import functools
import hashlib
import platform
import subprocess
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

import swarm_nf_ros
from swarm_nf_ros import _compiled

__all__ = ["COMPILED", "CodeVersion", "code_version", "result_sources"]

_ROOT = Path(swarm_nf_ros.__file__).parent
COMPILED = ("core._learner", "world._physics")
_NOT_RUN = {"cli.py", "plots.py"}
"""Top-level modules a headless run never imports."""
_RUN_PACKAGES = ("core", "world")


def result_sources() -> list[Path]:
    """The package's source files that a cell's result depends on (tests/sweep checks that a
    cell imports nothing else of the package)."""
    files = [p for p in _ROOT.glob("*.py") if p.name not in _NOT_RUN]
    for package in _RUN_PACKAGES:
        files += _ROOT.joinpath(package).glob("*.py")
    files.append(_ROOT / "sweep" / "cell.py")
    return sorted(files)


@dataclass(frozen=True)
class CodeVersion:
    package: str
    sources: str
    """SHA-256 over :func:`result_sources`, by relative path."""
    compiled: tuple[tuple[str, str], ...]
    numpy: str
    python: str
    commit: str | None
    """The checkout's git commit (``+changes`` when the package differs from it); None where
    the package is not a git checkout. Not part of :meth:`identity`."""

    def identity(self) -> dict[str, Any]:
        """What must be equal for two results to be interchangeable."""
        return {"package": self.package, "sources": self.sources,
                "compiled": dict(self.compiled), "numpy": self.numpy, "python": self.python}

    def short(self) -> str:
        return f"swarm_nf_ros {self.package}, sources {self.sources[:12]}, numpy {self.numpy}, " \
               f"Python {self.python}"


def _sources_digest() -> str:
    digest = hashlib.sha256()
    for path in result_sources():
        digest.update(path.relative_to(_ROOT).as_posix().encode() + b"\0")
        digest.update(hashlib.sha256(path.read_bytes()).digest())
    return digest.hexdigest()


def _commit() -> str | None:
    def git(*args: str) -> str:
        return subprocess.run(["git", "-C", str(_ROOT), *args], capture_output=True, text=True,
                              timeout=10, check=True).stdout.strip()

    try:
        head = git("rev-parse", "HEAD")
        changed = git("status", "--porcelain", "--", ".")
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{head}+changes" if changed else head


@functools.cache
def code_version() -> CodeVersion:
    """This process's :class:`CodeVersion` (computed once)."""
    compiled = tuple(
        (name, str(getattr(_compiled.load(name), "SOURCE_SHA256", ""))) for name in COMPILED
    )
    return CodeVersion(
        package=swarm_nf_ros.__version__, sources=_sources_digest(), compiled=compiled,
        numpy=np.__version__, python=platform.python_version(), commit=_commit(),
    )
