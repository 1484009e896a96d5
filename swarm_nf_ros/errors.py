"""Domain errors. Every message names the file, field or value at fault."""

from __future__ import annotations

import errno

__all__ = [
    "EXIT_BAD_INPUT", "BuildError", "CheckpointError", "ConfigError", "SwarmNfError",
    "UnknownScenarioError", "describe_os_error",
]

EXIT_BAD_INPUT = 2
"""The exit status of a command or node script refused its input (a flag, a file, a parameter)."""


def describe_os_error(exc: BaseException) -> str:
    """``No space left on device (ENOSPC)`` for an OSError; the message of anything else."""
    if isinstance(exc, OSError) and exc.errno is not None:
        name = errno.errorcode.get(exc.errno, str(exc.errno))
        return f"{exc.strerror or exc} ({name})"
    return str(exc)


class SwarmNfError(Exception):
    """Base class of every error this package raises on purpose."""


class ConfigError(SwarmNfError):
    """A configuration value, key or file is invalid."""


class UnknownScenarioError(ConfigError):
    """A scenario name that is not a preset."""


class CheckpointError(SwarmNfError):
    """A saved learner file is missing, corrupt or of another version."""


class BuildError(SwarmNfError, ImportError):
    """The learner's compiled core is missing or older than its source."""
