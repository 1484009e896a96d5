"""Where a recorder's threads run: in the background while it keeps up, at normal priority the
moment it lags. Linux only; no rclpy.

In Linux's SCHED_IDLE class a thread runs only on a core nothing else wants, so a recorder there
costs the lockstep little (docs/speed.md), but any other work on every core starves it: the world
then holds for it, and nothing else gives it the CPU back. So one thread of the recorder's
process (:class:`PriorityWatch`) stays at normal priority and wakes every
:data:`WATCH_PERIOD_S`. It asks the recorder how long ago it last took its messages and how old
the oldest message of its last batch was; past :data:`STALL_S` or :data:`LAG_S` it moves every
thread of the process back to SCHED_OTHER, DDS's receive threads included, for a stint that
doubles each time the background did not last (:class:`BackgroundPolicy`), then back to
SCHED_IDLE once the recorder has caught up.

Leaving SCHED_IDLE needs CAP_SYS_NICE (root has it) or an RLIMIT_NICE of at least 20 - nice
(sched(7)); an ordinary user has neither. The watch tries it on itself first, and where the
kernel refuses it the recorder stays at normal priority: slower, but it keeps up.
"""

from __future__ import annotations

import os
import threading
import time
from collections import deque
from collections.abc import Callable
from enum import Enum

__all__ = [
    "BackgroundPolicy",
    "LAG_S",
    "Priority",
    "PriorityWatch",
    "STALL_S",
    "WATCH_PERIOD_S",
    "leave_idle_refused",
    "set_threads",
]

WATCH_PERIOD_S = 0.02
STALL_S = 0.2
"""No batch taken for this long: the recorder is starved."""
LAG_S = 0.2
"""The oldest message of a batch written this long ago: the recorder is behind."""
HOLD_S = 2.0
"""The first stint at normal priority; it doubles after each background that did not last."""
MAX_HOLD_S = 120.0
SETTLED_S = 30.0
"""A background that lasted this long starts the stints at :data:`HOLD_S` again."""


class Priority(Enum):
    BACKGROUND = "SCHED_IDLE"
    NORMAL = "SCHED_OTHER"


class BackgroundPolicy:
    """When to leave the background and when to go back (see the module docstring); plain
    calls with the time in."""

    def __init__(self, now: float) -> None:
        self.priority = Priority.BACKGROUND
        self.switches = 0
        """Times it left the background."""
        self.normal_s = 0.0
        """Seconds spent at normal priority, stints ended so far."""
        self.hold_s = HOLD_S / 2
        """The length of the last (or current) stint at normal priority."""
        self._since = now

    def update(self, now: float, stalled_s: float, lag_s: float) -> Priority | None:
        """The recorder last took its messages ``stalled_s`` ago, and the oldest of its last
        batch was ``lag_s`` old (0 for an empty one): the new priority, or None for no change."""
        stint = now - self._since
        if self.priority is Priority.BACKGROUND:
            if stalled_s <= STALL_S and lag_s <= LAG_S:
                return None
            self.hold_s = HOLD_S if stint >= SETTLED_S else min(2 * self.hold_s, MAX_HOLD_S)
            self.switches += 1
            self.priority = Priority.NORMAL
        else:
            if stint < self.hold_s or stalled_s > STALL_S / 2 or lag_s > LAG_S / 2:
                return None
            self.normal_s += stint
            self.priority = Priority.BACKGROUND
        self._since = now
        return self.priority

    def normal_total(self, now: float) -> float:
        """Seconds at normal priority so far, the current stint included."""
        current = now - self._since if self.priority is Priority.NORMAL else 0.0
        return self.normal_s + current


def _policy(priority: Priority) -> int:
    return int(getattr(os, priority.value))


def set_threads(priority: Priority, skip: int | None = None) -> int:
    """Move every thread of this process but ``skip`` (a native thread id) to ``priority``;
    returns how many were moved (OSError: the kernel refused)."""
    moved = 0
    policy, param = _policy(priority), os.sched_param(0)
    for tid in os.listdir("/proc/self/task"):
        if int(tid) == skip:
            continue
        try:
            os.sched_setscheduler(int(tid), policy, param)
            moved += 1
        except ProcessLookupError:  # a thread that ended meanwhile
            continue
    return moved


def leave_idle_refused() -> str | None:
    """Try SCHED_IDLE and back on the calling thread (RLIMIT_NICE raised to its hard limit
    first): None if the kernel allows it, else why not. A refused thread stays in SCHED_IDLE."""
    if not (hasattr(os, "SCHED_IDLE") and os.path.isdir("/proc/self/task")):
        return "background recording needs Linux's SCHED_IDLE"
    try:
        import resource

        soft, hard = resource.getrlimit(resource.RLIMIT_NICE)
        if soft != hard:
            resource.setrlimit(resource.RLIMIT_NICE, (hard, hard))
    except (ImportError, OSError, ValueError):
        pass
    param = os.sched_param(0)
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, param)
    except OSError as exc:
        return f"SCHED_IDLE refused ({exc.strerror})"
    try:
        os.sched_setscheduler(0, os.SCHED_OTHER, param)
    except OSError as exc:
        return (f"the kernel does not let this process leave SCHED_IDLE ({exc.strerror}: it "
                "needs CAP_SYS_NICE or RLIMIT_NICE >= 20)")
    return None


class PriorityWatch:
    """The thread that keeps the rest of the process in SCHED_IDLE while ``observe(now)`` (the
    seconds since the recorder last took its messages, the age of the oldest message of its
    last batch) says it keeps up. Its log lines wait in :attr:`notices` for the recorder's own
    thread to log them."""

    def __init__(self, observe: Callable[[float], tuple[float, float]]) -> None:
        self._observe = observe
        self.notices: deque[str] = deque()
        self.policy: BackgroundPolicy | None = None
        """None until the watch has entered the background (and for good, if it cannot)."""
        self._stop = threading.Event()
        self._lock = threading.Lock()
        self._thread = threading.Thread(target=self._run, name="priority-watch", daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        """End the watch and put every thread back at normal priority (to finish the bag)."""
        self._stop.set()
        self._thread.join(timeout=5.0)
        with self._lock:
            if self.policy is not None and self.policy.priority is Priority.BACKGROUND:
                set_threads(Priority.NORMAL)

    def summary(self, now: float) -> str | None:
        policy = self.policy
        if policy is None or not policy.switches:
            return None
        return (f"left the background {policy.switches} time(s) for lagging, "
                f"{policy.normal_total(now):.1f} s at normal priority in all")

    def _run(self) -> None:
        refused = leave_idle_refused()
        if refused is not None:
            self.notices.append(f"{refused}: recording at normal priority")
            return
        me = threading.get_native_id()
        with self._lock:
            if self._stop.is_set():
                return
            try:
                moved = set_threads(Priority.BACKGROUND, skip=me)
            except OSError as exc:
                set_threads(Priority.NORMAL, skip=me)
                self.notices.append(f"SCHED_IDLE refused ({exc.strerror}): recording at "
                                    "normal priority")
                return
            self.policy = policy = BackgroundPolicy(time.monotonic())
        self.notices.append(f"recording in the background (SCHED_IDLE, {moved} threads), at "
                            "normal priority whenever it lags")
        while not self._stop.wait(WATCH_PERIOD_S):
            now = time.monotonic()
            stalled_s, lag_s = self._observe(now)
            with self._lock:
                if self._stop.is_set():
                    return
                change = policy.update(now, stalled_s, lag_s)
                try:
                    if change is not None:
                        set_threads(change, skip=me)
                except OSError as exc:  # not expected once the probe passed
                    set_threads(Priority.NORMAL, skip=me)
                    self.policy = None
                    self.notices.append(f"cannot change priority ({exc.strerror}): recording "
                                        "at normal priority")
                    return
            if change is Priority.NORMAL:
                self.notices.append(
                    f"lagging (nothing taken for {stalled_s:.2f} s, the oldest message "
                    f"{lag_s:.2f} s old): normal priority for {policy.hold_s:.0f} s at least")
            elif change is Priority.BACKGROUND:
                self.notices.append("caught up: back in the background")
