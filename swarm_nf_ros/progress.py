"""Progress over episodes (``swarm-nf run``, ``swarm-nf train``): a bar on a terminal, a line
now and then anywhere else.

A tqdm bar redraws itself with carriage returns; written to a file or a pipe (a CI log, ``>
run.log``) every redraw becomes a line of its own. So the bar is only shown where the stream is
a terminal; elsewhere :class:`LineProgress` prints one line every ``interval_s`` seconds and one
at the end.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, Protocol, TextIO

__all__ = ["LINE_INTERVAL_S", "LineProgress", "Progress", "episode_progress"]

LINE_INTERVAL_S = 10.0


class Progress(Protocol):
    def episode_done(self, steps: int | None) -> None:
        """One more episode, of ``steps`` steps (None: not known here)."""

    def close(self) -> None: ...


class _Bar:
    def __init__(self, total: int, name: str, stream: TextIO) -> None:
        from tqdm import tqdm

        self._bar: Any = tqdm(total=total, desc=name, unit="ep", dynamic_ncols=True, file=stream)

    def episode_done(self, steps: int | None) -> None:
        self._bar.update(1)
        if steps is not None:
            self._bar.set_postfix(steps=steps, refresh=False)

    def close(self) -> None:
        self._bar.close()


class LineProgress:
    """``<name>: <done>/<total> episodes, last <steps> steps``, at most once per
    ``interval_s`` seconds, and once more at :meth:`close` if anything is new."""

    def __init__(
        self,
        total: int,
        name: str,
        stream: TextIO,
        interval_s: float = LINE_INTERVAL_S,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.total = total
        self.name = name
        self.done = 0
        self._stream = stream
        self._interval_s = interval_s
        self._clock = clock
        self._last_line_at = clock()
        self._steps: int | None = None
        self._shown = 0

    def episode_done(self, steps: int | None) -> None:
        self.done += 1
        self._steps = steps
        if self._clock() - self._last_line_at >= self._interval_s:
            self._line()

    def close(self) -> None:
        if self.done != self._shown:
            self._line()

    def _line(self) -> None:
        last = "" if self._steps is None else f", last {self._steps} steps"
        self._stream.write(f"{self.name}: {self.done}/{self.total} episodes{last}\n")
        self._stream.flush()
        self._last_line_at = self._clock()
        self._shown = self.done


def episode_progress(
    total: int, name: str, stream: TextIO | None = None, interval_s: float = LINE_INTERVAL_S
) -> Progress:
    """A tqdm bar if ``stream`` (default stderr) is a terminal, else a :class:`LineProgress`."""
    stream = sys.stderr if stream is None else stream
    isatty = getattr(stream, "isatty", None)
    if isatty is not None and isatty():
        return _Bar(total, name, stream)
    return LineProgress(total, name, stream, interval_s)
