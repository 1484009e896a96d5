"""Progress over a sweep's cells: done, running, failed and the time left. A tqdm bar on a
terminal; elsewhere a line at most every :data:`LINE_INTERVAL_S` seconds, and one at the end
(as :mod:`swarm_nf_ros.progress` does for episodes)."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO

__all__ = ["CellProgress", "LINE_INTERVAL_S", "cell_progress"]

LINE_INTERVAL_S = 5.0


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    if seconds >= 3600:
        return f"{seconds // 3600}h{seconds % 3600 // 60:02d}m"
    return f"{seconds // 60}m{seconds % 60:02d}s"


class CellProgress:
    """``<name>: <done>/<total> cells done, <running> running, <failed> failed, ETA <t>``.

    The ETA is the time per finished cell so far times the cells left (over the workers, since
    the rate is measured across all of them)."""

    def __init__(
        self,
        total: int,
        name: str,
        stream: TextIO,
        bar: bool,
        interval_s: float = LINE_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.name = name
        self.done = self.failed = self.running = 0
        self._stream = stream
        self._interval_s = interval_s
        self._clock = clock
        self._start = self._last_line_at = clock()
        self._shown: tuple[int, int, int] | None = None
        self._bar: Any = None
        if bar:
            from tqdm import tqdm

            self._bar = tqdm(total=total, desc=name, unit="cell", dynamic_ncols=True,
                             file=stream)

    def update(self, done: int = 0, failed: int = 0, running: int | None = None) -> None:
        self.done += done
        self.failed += failed
        if running is not None:
            self.running = running
        if self._bar is not None:
            self._bar.set_postfix(running=self.running, failed=self.failed, refresh=False)
            self._bar.update(done + failed)
        elif self._clock() - self._last_line_at >= self._interval_s:
            self._line()

    def eta_s(self) -> float | None:
        finished = self.done + self.failed
        if not finished:
            return None
        return (self._clock() - self._start) / finished * (self.total - finished)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()
        elif self._shown != (self.done, self.failed, self.running):
            self._line()

    def _line(self) -> None:
        eta = self.eta_s()
        left = "" if eta is None or self.done + self.failed == self.total else \
            f", ETA {_duration(eta)}"
        self._stream.write(f"{self.name}: {self.done}/{self.total} cells done, {self.running} "
                           f"running, {self.failed} failed{left}\n")
        self._stream.flush()
        self._last_line_at = self._clock()
        self._shown = (self.done, self.failed, self.running)


def cell_progress(total: int, name: str, stream: TextIO | None = None) -> CellProgress:
    """A bar if ``stream`` (default stderr) is a terminal, else lines."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    return CellProgress(total, name, stream, bar=bool(isatty is not None and isatty()))
