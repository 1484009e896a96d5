"""The learner's compiled core (``_learner.pyx``), refused when it is older than its source.

An edited ``_learner.pyx`` with the old build beside it would run the old arithmetic without a
word; the build records its source's SHA-256 and this module compares it at import.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from types import ModuleType

from swarm_nf_ros.errors import BuildError

__all__ = ["learner"]

_SOURCE = Path(__file__).with_name("_learner.pyx")


def _load() -> ModuleType:
    try:
        from swarm_nf_ros.core import _learner
    except ImportError as exc:
        raise BuildError(
            f"swarm_nf_ros.core._learner is not built ({exc}): run `make build` in the checkout"
            " (or `pip install -e .`)"
        ) from None
    built = _learner.SOURCE_SHA256
    if built and _SOURCE.exists() and hashlib.sha256(_SOURCE.read_bytes()).hexdigest() != built:
        raise BuildError(f"{_SOURCE} has changed since it was compiled: run `make build`")
    return _learner


learner = _load()
