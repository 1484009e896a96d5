"""The messages the recorder never got, counted from the writers' sequence numbers. No rclpy.

A DDS writer numbers its samples 1, 2, 3, ...; a reader that took sample k of a writer and then
sample k + 3 of the same writer lost two of them, whether the writer's history dropped them
before they were delivered or the reader's own history before they were taken. rclpy hands the
recorder each message's sequence number but not its writer, so the writers of a topic (the
arena's markers and the agents' frames share /swarm/markers; a respawned agent's new process
starts again at 1) are told apart by their numbering: a message continues the writer whose last
number is one less, else it is a gap after the nearest lower one, else (number 1, or below every
writer's) a new writer. Without losses the count is exactly zero; with one writer per topic it is
exact; with several it can put a gap on the wrong writer.

DDS reports lost samples too (rmw's ``message_lost`` event), but taking that event in rmw_fastrtps
8.4 (Jazzy) locks the event, then the reader, while the receive thread that reports a loss holds
the reader and waits for the event: a recorder that lost messages could deadlock for good, hear
nothing more, and ignore SIGINT (ros2/rmw_fastrtps#890). The numbering needs no callback.
"""

from __future__ import annotations

__all__ = ["LostMessages"]


class LostMessages:
    """Per topic, the messages lost so far (:attr:`lost`), from the numbers of those taken."""

    def __init__(self) -> None:
        self.lost: dict[str, int] = {}
        self._lasts: dict[str, list[int]] = {}
        """Per topic, the last number taken of each writer seen."""

    @property
    def total(self) -> int:
        return sum(self.lost.values())

    def taken(self, topic: str, number: int | None) -> int:
        """A message of ``topic`` numbered ``number`` by its writer was taken (None or below 1:
        not numbered, ignored); returns how many it shows lost."""
        if number is None or number < 1:
            return 0
        lasts = self._lasts.get(topic)
        if lasts is None:
            self._lasts[topic] = [number]
            return 0
        try:
            lasts[lasts.index(number - 1)] = number
            return 0
        except ValueError:
            pass
        below = [last for last in lasts if last < number]
        if not below:  # a writer new to this reader
            lasts.append(number)
            return 0
        nearest = max(below)
        lasts[lasts.index(nearest)] = number
        gap = number - 1 - nearest
        self.lost[topic] = self.lost.get(topic, 0) + gap
        return gap
