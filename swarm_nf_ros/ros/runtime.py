"""Spinning nodes: executors, spinning until a condition or a future, a node script's main(), and
the process plumbing around it. It knows no concrete node (the run of every node in one process
is :mod:`swarm_nf_ros.ros.system`)."""

from __future__ import annotations

import argparse
import os
import signal
import sys
import time
import typing
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, Protocol

import rclpy
from rclpy.context import Context
from rclpy.exceptions import ParameterException
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions
from rclpy.task import Future

from swarm_nf_ros.errors import EXIT_BAD_INPUT, SwarmNfError

__all__ = [
    "DISCOVERY_PROFILE",
    "LAUNCHER_PID_FLAG",
    "StopFlag",
    "die_with_launcher",
    "make_executor",
    "node_main",
    "params_file_error",
    "remove_stale_shm",
    "run_single_node",
    "spin_until",
    "spin_until_done",
    "use_fast_discovery",
]

EXIT_FAILED = 1
LINGER_S = 5.0
LAUNCHER_PID_FLAG = "--launcher-pid"
"""The node scripts' flag naming the launcher that started them: they end when it does."""
_PR_SET_PDEATHSIG = 1


def make_executor(context: Context | None = None, kind: str | None = None) -> Executor:
    """``events``: rclpy's EventsExecutor (several times faster for lockstep traffic);
    ``single``: the SingleThreadedExecutor. Default: $SWARM_NF_EXECUTOR, else ``events``."""
    kind = kind or os.environ.get("SWARM_NF_EXECUTOR", "events")
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        # It enables faulthandler on sys.stderr, which needs a real file descriptor; a captured
        # or notebook stderr has none, so it gets the process's own stderr for that moment.
        stderr = sys.stderr
        try:
            sys.stderr = sys.__stderr__
            return EventsExecutor(context=context)
        finally:
            sys.stderr = stderr
    return SingleThreadedExecutor(context=context)


def spin_until(
    executor: Executor, predicate: Callable[[], bool], timeout_s: float | None = None
) -> bool:
    """Spin until ``predicate()`` holds or ``timeout_s`` passes; returns the predicate."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    while not predicate():
        if deadline is not None and time.monotonic() >= deadline:
            return False
        executor.spin_once(timeout_sec=0.05)
    return True


DISCOVERY_PROFILE = Path(__file__).parent / "data" / "fastdds_discovery.xml"


def use_fast_discovery(env: dict[str, str] | None = None) -> None:
    """Point Fast DDS at our discovery profile unless the user chose one (before rclpy.init)."""
    target = os.environ if env is None else env
    target.setdefault("FASTRTPS_DEFAULT_PROFILES_FILE", str(DISCOVERY_PROFILE))


def spin_until_done(
    executor: Executor,
    future: Future,
    timeout_s: float | None = None,
    context: Context | None = None,
    stop: Callable[[], bool] | None = None,
) -> bool:
    """Spin until ``future`` completes (or ``timeout_s`` passes, or ``stop()`` holds), letting
    the executor run its callbacks back to back in between (no Python round trip per callback,
    as spin_once has)."""
    deadline = None if timeout_s is None else time.monotonic() + timeout_s
    context = rclpy.get_default_context() if context is None else context
    while not future.done():
        if stop is not None and stop():
            return False
        if not context.ok():  # shut down by a signal handler: spinning would return at once
            raise ExternalShutdownException()
        left = 0.5 if deadline is None else min(0.5, deadline - time.monotonic())
        if left <= 0:
            return False
        executor.spin_until_future_complete(future, timeout_sec=left)
    return True


SHM_DIR = Path("/dev/shm")


def remove_stale_shm(folder: Path = SHM_DIR, min_age_s: float = 1.0) -> int:
    """Remove Fast DDS shared-memory files whose owner has died; returns how many.

    A node process that ends with ``os._exit`` (see :func:`run_single_node`) or is killed
    leaves its segments behind (about 0.5 MiB each, several per process, in RAM until reboot).
    Fast DDS's own test tells a dead owner: each segment ``fastrtps_*`` has a lock file
    ``<segment>_el`` that the owner holds an flock on while it lives. Files younger than
    ``min_age_s`` are left alone, so a participant starting up right now is never touched.
    """
    import fcntl

    removed = 0
    now = time.time()
    for lock in sorted(folder.glob("fastrtps_*_el")):
        try:
            if now - lock.stat().st_mtime < min_age_s:
                continue
            fd = os.open(lock, os.O_RDWR)
        except OSError:
            continue
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            continue  # held: its owner is alive
        try:
            segment = lock.with_name(lock.name[: -len("_el")])
            for path in (segment, lock, folder / f"sem.{segment.name}_mutex"):
                try:
                    path.unlink()
                    removed += 1
                except FileNotFoundError:
                    pass
        finally:
            os.close(fd)
    return removed


def _bad_input(label: str, exc: BaseException | str) -> int:
    print(f"ERROR: {label}: {exc}", file=sys.stderr)
    return EXIT_BAD_INPUT


def params_file_error(argv: Sequence[str]) -> str | None:
    """What is wrong with a ``--params-file`` among the ROS arguments of ``argv`` (missing,
    unreadable, not YAML, not a mapping of node names to ``ros__parameters``), in one line; None
    if nothing is. rcl's own refusal is a multi-line traceback, so it is checked first."""
    import yaml

    args = list(argv)
    for k, arg in enumerate(args):
        if arg != "--params-file":
            continue
        if k + 1 >= len(args):
            return "--params-file: no file given"
        path = Path(args[k + 1])
        try:
            doc = yaml.safe_load(path.read_text())
        except FileNotFoundError:
            return f"--params-file {path}: no such file"
        except (OSError, UnicodeDecodeError) as exc:
            return f"--params-file {path}: not readable ({exc})"
        except yaml.YAMLError as exc:
            where = getattr(exc, "problem_mark", None)
            line = f" (line {where.line + 1})" if where is not None else ""
            return f"--params-file {path}: not valid YAML{line}"
        if not isinstance(doc, dict) or not all(
            isinstance(v, dict) and isinstance(v.get("ros__parameters"), dict)
            for v in doc.values()
        ):
            return (f"--params-file {path}: not a ROS parameter file (want node names, each "
                    "with a ros__parameters mapping)")
    return None


def die_with_launcher(launcher_pid: int) -> bool:
    """Have Linux send this process SIGTERM when its parent ends, then check that the parent is
    still ``launcher_pid``; False if the launcher ended before (this process is an orphan).

    Set here at start-up rather than by the launcher between fork and exec (``preexec_fn``),
    which can deadlock in a parent that already runs DDS threads. SIGTERM stops a node as
    Ctrl-C does (:class:`StopFlag`): it saves its work and exits.
    """
    import ctypes

    try:
        ctypes.CDLL("libc.so.6", use_errno=True).prctl(_PR_SET_PDEATHSIG, signal.SIGTERM)
    except OSError:  # not Linux: the launcher's own stop is all there is
        pass
    return os.getppid() == launcher_pid


def node_main(
    parser: argparse.ArgumentParser,
    argv: Sequence[str] | None,
    build: Callable[[argparse.Namespace], tuple[Callable[[], Any], str]],
    *,
    hard_exit: bool = False,
) -> int:
    """A node script's main(): parse its own arguments (ROS arguments removed), then
    :func:`run_single_node` with the factory and label ``build`` makes of them."""
    from rclpy.utilities import remove_ros_args

    parser.add_argument(
        LAUNCHER_PID_FLAG, type=int, metavar="PID",
        help="end when process PID, the launcher that started this node, ends (swarm-nf run "
             "passes it; a node started by hand outlives its shell as any program does)")
    argv = list(sys.argv if argv is None else argv)
    ros_error: str | None = None
    try:
        own = remove_ros_args(args=argv)[1:]
    except RuntimeError as exc:  # rcl's RCLInvalidROSArgsError (it also reads --params-file)
        own = argv[1:argv.index("--ros-args")] if "--ros-args" in argv else argv[1:]
        lines = str(exc).strip().splitlines()
        ros_error = f"ROS refused the arguments: {lines[0] if lines else type(exc).__name__}"
    try:
        args = parser.parse_args(own)
    except SystemExit as exc:
        return int(exc.code or 0)
    factory, label = build(args)
    if args.launcher_pid is not None and not die_with_launcher(args.launcher_pid):
        print(f"ERROR: {label}: its launcher (pid {args.launcher_pid}) has ended; not starting",
              file=sys.stderr)
        return EXIT_FAILED
    problem = params_file_error(argv) or ros_error
    if problem is not None:
        return _bad_input(label, problem)
    return run_single_node(factory, argv, label, hard_exit=hard_exit)


def run_single_node(
    factory: Callable[[], Any], argv: Sequence[str], label: str, *, hard_exit: bool = False
) -> int:
    """init / build / spin until the node is done / destroy / shutdown, as a script's main().

    ``hard_exit`` ends the process with ``os._exit`` once the work is saved and the output
    flushed, skipping the node's DDS teardown: Fast DDS 2.14 can busy-spin forever in
    ``destroy_node`` when a peer process exits at the same moment, and a process that is about
    to end loses nothing by not tearing down.
    """
    code = _run_single_node(factory, argv, label, destroy=not hard_exit)
    if hard_exit:
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    return code


class RunnableNode(Protocol):
    """What the scripts need of a node: the world and the agent both provide it."""

    done: Future

    @property
    def error(self) -> str | None: ...

    def ready_to_exit(self) -> bool: ...

    def on_shutdown(self) -> None: ...

    def destroy_node(self) -> None: ...


class StopFlag:
    """While entered, SIGINT and SIGTERM only set :attr:`requested`, which the spin loops test
    between short spins.

    rclpy's own handlers, or a KeyboardInterrupt, would land wherever the main thread happens to
    be (a learner update, a bag write, rclpy callbacks and executor internals, where it can be
    swallowed or turned into another error); with the flag a node stops between callbacks, on a
    live context, and saves its work whole, and the launcher stops its children and writes its
    report. A handled signal is also reset to the default in children at exec, so Ctrl-C works
    even where SIGINT was inherited as ignored (a shell's background job, a CI runner).
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: dict[signal.Signals, Any] = {}

    def __enter__(self) -> StopFlag:
        self._previous = {
            sig: signal.signal(sig, self.handle) for sig in (signal.SIGINT, signal.SIGTERM)
        }
        return self

    def __exit__(self, *_exc: object) -> None:
        for sig, handler in self._previous.items():
            signal.signal(sig, handler)

    def handle(self, _signum: int, _frame: Any) -> None:
        self.requested = True


def _run_single_node(
    factory: Callable[[], Any], argv: Sequence[str], label: str, destroy: bool
) -> int:
    use_fast_discovery()
    try:
        rclpy.init(args=list(argv), signal_handler_options=SignalHandlerOptions.NO)
    except RuntimeError as exc:  # rcl's RCLError: bad ROS arguments, a parameter file it refuses
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        return _bad_input(label, f"ROS refused the arguments: {first}")
    node: RunnableNode | None = None
    try:
        with StopFlag() as stop:  # left (the handlers restored) before the node is destroyed
            try:
                node = factory()
            except (SwarmNfError, ParameterException) as exc:
                return _bad_input(label, exc)
            executor = make_executor()
            executor.add_node(typing.cast(Node, node))
            try:
                spin_until_done(executor, node.done, stop=lambda: stop.requested)
                if stop.requested:
                    node.on_shutdown()
                    return 130
                # e.g. the world lets the agents hear the last event before its writers go away.
                spin_until(executor, lambda: stop.requested or node.ready_to_exit(), LINGER_S)
            except (KeyboardInterrupt, ExternalShutdownException):
                node.on_shutdown()
                return 130
            if node.error:
                print(f"ERROR: {label}: {node.error}", file=sys.stderr)
                return EXIT_FAILED
            return 0
    finally:
        if node is not None and destroy:
            node.destroy_node()
        rclpy.try_shutdown()
