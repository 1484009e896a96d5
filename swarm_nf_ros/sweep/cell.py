"""One cell on a worker: the run ``swarm-nf train --runs 1 --seed S`` makes, returned as bytes.

Workers share no disk with the driver: the run's record travels back as JSON, and the driver
writes it. This module imports no engine; the engine calls :func:`run_cell`.
"""

from __future__ import annotations

import json
import os
import socket
import tempfile
from pathlib import Path
from typing import Any

from swarm_nf_ros.config import ScenarioConfig, from_mapping
from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.sweep.version import code_version
from swarm_nf_ros.train import train_run

__all__ = ["WorkerMismatch", "run_cell", "worker_identity"]


class WorkerMismatch(SwarmNfError):
    """A worker whose code version is not the driver's."""

    def __init__(self, mine: dict[str, Any], host: str) -> None:
        super().__init__(f"{host} has other code: {json.dumps(mine, sort_keys=True)}")
        self.mine = mine
        self.host = host

    def __reduce__(self) -> tuple[type[WorkerMismatch], tuple[dict[str, Any], str]]:
        return (WorkerMismatch, (self.mine, self.host))


def worker_identity() -> dict[str, Any]:
    """This process's code identity and host (the driver checks every worker's first)."""
    return {"code": code_version().identity(), "host": socket.gethostname(), "pid": os.getpid()}


def run_cell(config: dict[str, Any], expected: dict[str, Any]) -> bytes:
    """Run the scenario ``config`` (one run, its seed in ``experiment.seed``) if this worker's
    code is ``expected``; :class:`WorkerMismatch` otherwise. Returns the run's JSON."""
    mine = code_version().identity()
    if mine != expected:
        raise WorkerMismatch(mine, socket.gethostname())
    scenario = from_mapping(ScenarioConfig, config)
    exp = scenario.experiment
    if exp.pretrain is not None and exp.init_from is None:
        with tempfile.TemporaryDirectory(prefix="swarm-nf-cell-") as tmp:
            record = train_run(scenario, 0, Path(tmp))
    else:
        record = train_run(scenario, 0)
    return json.dumps({"run": record, "host": socket.gethostname(), "pid": os.getpid()},
                      separators=(",", ":")).encode()
