"""The cells on Dask distributed: a local cluster on all cores by default, or a running one.

Dask was chosen over Ray by measurement (docs/sweeps.md): it starts in a third of the time, its
install is a sixth the size, and a cluster is two commands (``dask scheduler``, ``dask worker
ADDRESS``). Dask does the scheduling and the transport; this module only submits cells, checks
the workers' code and sorts out what comes back. Importing it needs the ``sweep`` extra.
"""

from __future__ import annotations

import logging
import multiprocessing
import os
import signal
import tempfile
from collections.abc import Callable, Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass
from typing import Any

from swarm_nf_ros.errors import SwarmNfError
from swarm_nf_ros.sweep.cell import WorkerMismatch, run_cell, worker_identity

try:
    import dask
    import distributed
except ImportError as exc:  # pragma: no cover - the CLI checks this first, with its own line
    raise ImportError(f"swarm-nf sweep needs Dask distributed: {exc}") from exc

__all__ = ["RETRIES", "Engine", "EngineError", "open_engine"]

RETRIES = 2
"""Times a cell whose worker died is tried again, before it is reported failed."""
_CONNECT_TIMEOUT_S = 10.0
_WORKERS_TIMEOUT_S = 60.0


class EngineError(SwarmNfError):
    """The cluster cannot be started or reached, or has no worker to use."""


@dataclass(frozen=True)
class Outcome:
    """What came back for one submitted cell."""

    digest: str
    result: bytes | None = None
    worker: str = ""
    error: str | None = None


def _task(config: dict[str, Any], expected: dict[str, Any]) -> tuple[bytes, str]:
    """A cell on a worker: its JSON, and the worker's address (for the record)."""
    address = distributed.get_worker().address
    try:
        return run_cell(config, expected), address
    except WorkerMismatch as exc:
        raise WorkerMismatch(exc.mine, address) from None


def _identity() -> dict[str, Any]:
    return worker_identity()


def dask_setup(worker: Any) -> None:
    """In a local worker process, at its start (Dask's ``preload`` hook): Ctrl-C is the
    driver's, which stops the cluster; the workers, in the terminal's process group too, would
    otherwise each die with a traceback of their own."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _preload_forkserver(stack: ExitStack) -> None:
    """Local workers are forked from a server that has already imported Dask and the runner,
    instead of each starting Python afresh (spawn): the cluster starts in about half the time.
    """
    if "forkserver" not in multiprocessing.get_all_start_methods():
        return
    stack.enter_context(dask.config.set({"distributed.worker.multiprocessing-method": "forkserver"}))
    ctx = distributed.utils.get_mp_context()
    ctx.set_forkserver_preload(["distributed", "swarm_nf_ros.sweep.engine"])


class Engine:
    """A Dask client with the cells' submission, the workers' check and the bookkeeping."""

    def __init__(self, client: Any, address: str) -> None:
        self.client = client
        self.address = address
        self.refused: dict[str, str] = {}
        self._futures: dict[Any, tuple[str, dict[str, Any], dict[str, Any]]] = {}
        self._queue: list[tuple[str, dict[str, Any], dict[str, Any]]] = []
        self._submitted = 0

    def check_workers(self, expected: Mapping[str, Any], say: Callable[[str], None]) -> int:
        """Refuse every worker whose code is not ``expected`` (one line each); the number of
        workers left. :class:`EngineError` if none is."""
        if not self.client.nthreads():
            try:
                self.client.wait_for_workers(1, timeout=_WORKERS_TIMEOUT_S)
            except TimeoutError:
                raise EngineError(f"{self.address}: no worker joined the scheduler within "
                                  f"{_WORKERS_TIMEOUT_S:g} s (start them with `dask worker "
                                  "ADDRESS`, docs/sweeps.md)") from None
        found = self.client.run(_identity, on_error="return")
        for worker, answer in sorted(found.items()):
            if isinstance(answer, BaseException):
                self._refuse(worker, f"cannot run swarm_nf_ros there "
                             f"({type(answer).__name__}: {answer})", say)
            elif answer.get("code") != dict(expected):
                self._refuse(worker, _differs(answer.get("code", {}), expected), say)
        good = len(found) - len(self.refused)
        if good == 0:
            raise EngineError(f"{self.address}: no worker has this driver's code "
                              f"({len(found)} refused); install the same swarm_nf_ros on "
                              "every machine (docs/sweeps.md)")
        return good

    def _refuse(self, worker: str, why: str, say: Callable[[str], None]) -> None:
        if worker not in self.refused:
            self.refused[worker] = why
            say(f"refused worker {worker}: {why}")

    def submit(self, digest: str, config: dict[str, Any], expected: dict[str, Any]) -> None:
        """Queue a cell; :meth:`wait` hands it to Dask when a worker's thread is free."""
        self._queue.append((digest, config, expected))

    def _fill(self) -> None:
        """Keep as many cells with Dask as the usable workers have threads, so that a cell
        is only ever on a worker that runs it: a worker's death then counts against the
        cells it was running, not against cells waiting behind them (Dask queues a small
        batch of tasks on the workers themselves)."""
        threads = self.client.nthreads()
        usable = [w for w in threads if w not in self.refused]
        room = max(1, sum(threads[w] for w in usable)) - len(self._futures)
        while self._queue and room > 0:
            digest, config, expected = self._queue.pop(0)
            self._submitted += 1
            kwargs: dict[str, Any] = {}
            if self.refused:
                kwargs = {"workers": usable, "allow_other_workers": False}
            future = self.client.submit(_task, config, expected, pure=False,
                                        key=f"cell-{digest[:16]}-{self._submitted}", **kwargs)
            self._futures[future] = (digest, config, expected)
            room -= 1

    @property
    def pending(self) -> int:
        return len(self._futures) + len(self._queue)

    def running(self) -> int:
        """The submitted cells that a worker is running now."""
        mine = {f.key for f in self._futures}
        threads = self.client.nthreads()
        return sum(min(threads.get(w, 1), sum(k in mine for k in keys))
                   for w, keys in self.client.processing().items())

    def wait(self, timeout_s: float, say: Callable[[str], None]) -> list[Outcome]:
        """The cells finished or failed within ``timeout_s``; a cell a refused worker turned
        down is submitted again, to the others."""
        self._fill()
        if not self._futures:
            return []
        try:
            done, _ = distributed.wait(list(self._futures), timeout=timeout_s,
                                       return_when="FIRST_COMPLETED")
        except TimeoutError:
            return []
        out = []
        for future in done:
            digest, config, expected = self._futures.pop(future)
            if future.status == "finished":
                result, worker = future.result()
                out.append(Outcome(digest, result, worker))
                continue
            exc = future.exception() if future.status == "error" else None
            if isinstance(exc, WorkerMismatch):
                self._refuse(exc.host, _differs(exc.mine, expected), say)
                if len(self.refused) >= len(self.client.scheduler_info()["workers"]):
                    out.append(Outcome(digest, error="no worker with this driver's code left"))
                else:
                    self.submit(digest, config, expected)
            elif isinstance(exc, distributed.KilledWorker):
                out.append(Outcome(digest, error=f"its worker died {RETRIES + 1} times"))
            else:
                why = f"{type(exc).__name__}: {exc}" if exc is not None else future.status
                out.append(Outcome(digest, error=why.splitlines()[0] if why else "failed"))
        self._fill()
        return out

    def cancel(self) -> None:
        self._queue.clear()
        if self._futures:
            self.client.cancel(list(self._futures))
            self._futures.clear()


def _differs(theirs: Mapping[str, Any], mine: Mapping[str, Any]) -> str:
    diff = [f"{k} {_short(theirs.get(k))} (driver: {_short(mine.get(k))})"
            for k in sorted(set(theirs) | set(mine)) if theirs.get(k) != mine.get(k)]
    return "its swarm_nf_ros differs from the driver's: " + ", ".join(diff)


def _short(value: Any) -> str:
    if isinstance(value, str) and len(value) == 64:
        return value[:12]
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_short(v)}" for k, v in sorted(value.items())) + "}"
    return str(value)


@contextmanager
def open_engine(address: str | None, workers: int | None) -> Iterator[Engine]:
    """A local cluster of ``workers`` processes (default: one per core), or the running
    cluster whose scheduler is at ``address`` (``tcp://host:8786``)."""
    with ExitStack() as stack:
        stack.enter_context(dask.config.set({
            "distributed.scheduler.allowed-failures": RETRIES,
            # A worker holds only the cells it runs: a worker's death then counts against
            # those cells alone, not against cells queued behind them.
            "distributed.scheduler.worker-saturation": 1.0,
            # Dask's statistical profiler samples each worker's stack every 10 ms, taking the
            # GIL from the cell it runs.
            "distributed.worker.profile.enabled": False,
            # A sweep says what failed in its own words; Dask's logs would repeat it.
            "distributed.admin.log-format": "%(message)s",
        }))
        logger = logging.getLogger("distributed")
        level = logger.level
        logger.setLevel(logging.CRITICAL)
        stack.callback(logger.setLevel, level)
        if address is None:
            _preload_forkserver(stack)
            n = workers or os.cpu_count() or 1
            cluster = stack.enter_context(distributed.LocalCluster(
                n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                silence_logs=logging.CRITICAL, preload=[__name__],
                local_directory=stack.enter_context(
                    tempfile.TemporaryDirectory(prefix="swarm-nf-sweep-"))))
            client = stack.enter_context(distributed.Client(cluster))
            where = f"a local cluster of {n} worker(s)"
        else:
            try:
                client = stack.enter_context(
                    distributed.Client(address, timeout=_CONNECT_TIMEOUT_S))
            except (OSError, TimeoutError) as exc:
                raise EngineError(f"--address {address}: no Dask scheduler answers there "
                                  f"({type(exc).__name__}: {exc})".splitlines()[0]) from None
            except ValueError as exc:
                raise EngineError(f"--address {address}: {exc}") from None

            def allowed_failures(dask_scheduler: Any, retries: int) -> int:
                # Nested, so that it travels by value: the scheduler's machine needs no
                # swarm_nf_ros.
                dask_scheduler.allowed_failures = retries
                return retries

            client.run_on_scheduler(allowed_failures, retries=RETRIES)
            where = address
        yield Engine(client, where)
