"""The compiled modules (``core/_learner.pyx``, ``world/_physics.pyx``), refused when older than
their source.

An edited ``.pyx`` with the old build beside it would run the old arithmetic without a word; each
build records its source's SHA-256 and :func:`load` compares it at import.
"""

from __future__ import annotations

import hashlib
import importlib
from pathlib import Path
from types import ModuleType

from swarm_nf_ros.errors import BuildError

__all__ = ["load"]

_ROOT = Path(__file__).parent


def load(name: str) -> ModuleType:
    """Import ``swarm_nf_ros.<name>`` (say ``core._learner``), checked against its ``.pyx``."""
    try:
        module = importlib.import_module(f"swarm_nf_ros.{name}")
    except ImportError as exc:
        raise BuildError(
            f"swarm_nf_ros.{name} is not built ({exc}): run `make build` in the checkout"
            " (or `pip install -e .`)"
        ) from None
    source = _ROOT.joinpath(*name.split(".")).with_suffix(".pyx")
    built = getattr(module, "SOURCE_SHA256", "")
    if built and source.exists() and hashlib.sha256(source.read_bytes()).hexdigest() != built:
        raise BuildError(f"{source} has changed since it was compiled: run `make build`")
    return module
