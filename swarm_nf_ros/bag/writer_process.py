"""A :class:`~swarm_nf_ros.bag.writer.BagWriter` in a child process of its own.

The recorder on the executor of an in-process run shares one thread with the world and the
agents, so writing MCAP records there would be added to every lockstep step.
:class:`BagWriterProcess` is a :class:`~swarm_nf_ros.bag.writer.BagSink` like the writer, but
:meth:`~BagWriterProcess.write` only packs the message into a batch that
:meth:`~BagWriterProcess.flush` sends down a pipe, and a child process (``python -m
swarm_nf_ros.bag.writer_process``) writes the bag on another core
(``benchmarks/bench_ros.py`` measures what recording costs either way).

Nothing is lost on the way: a full pipe blocks the sender until the child has caught up, and a
child whose parent dies (its pipe closed without a close request) still finalises the bag with
everything it was sent. The child ignores SIGINT and SIGTERM, which a terminal or a launcher
sends to the whole process group: it ends when its parent closes the bag or is gone.

Frames on the child's stdin: a kind byte and a 4-byte little-endian length, then the payload:
``O`` open (JSON: root, name, custom_data, compression), ``T`` topic (JSON: name, type_name,
qos), ``M`` a batch of messages (each: topic index u16, log time i64, length u32, the CDR
bytes), ``C`` custom data (JSON), ``X`` close. The child answers ``O`` and ``X`` with one JSON line on its stdout.
"""

from __future__ import annotations

import dataclasses
import fcntl
import json
import signal
import struct
import subprocess
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import IO, Any

from swarm_nf_ros.bag.writer import BagError, BagWriter, Compression, QosSpec

__all__ = ["BagWriterProcess"]

_FRAME = struct.Struct("<cI")
_MESSAGE = struct.Struct("<HqI")
_PIPE_BYTES = 1 << 20
"""The pipe to the child holds this much (Linux F_SETPIPE_SZ) before the sender waits."""
_F_SETPIPE_SZ = 1031
_CLOSE_TIMEOUT_S = 60.0


class BagWriterProcess:
    """Write one bag from a child process; a :class:`~swarm_nf_ros.bag.writer.BagSink`."""

    def __init__(self, root: str | Path, name: str, custom_data: Mapping[str, str] | None = None,
                 compression: Compression = "zstd"):
        self.folder = Path(root) / name
        self.name = name
        self.mcap_path = self.folder / f"{name}_0.mcap"
        self._proc = subprocess.Popen(
            [sys.executable, "-m", "swarm_nf_ros.bag.writer_process"],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
        )
        assert self._proc.stdin is not None and self._proc.stdout is not None
        self._pipe: IO[bytes] = self._proc.stdin
        try:
            fcntl.fcntl(self._pipe.fileno(), _F_SETPIPE_SZ, _PIPE_BYTES)
        except OSError:
            pass  # a smaller pipe only makes the sender wait sooner
        self._topics: dict[str, int] = {}
        self._batch: list[bytes] = []
        self._closed = False
        self._send(b"O", json.dumps(
            {"root": str(root), "name": name, "custom_data": dict(custom_data or {}),
             "compression": compression}).encode())
        self._answer()

    def add_topic(self, name: str, type_name: str, qos: QosSpec) -> None:
        if name in self._topics:
            return
        self._topics[name] = len(self._topics)
        self._send(b"T", json.dumps(
            {"name": name, "type_name": type_name, "qos": dataclasses.asdict(qos)}).encode())

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """Add one message to the batch that :meth:`flush` sends."""
        self._batch.append(_MESSAGE.pack(self._topics[topic], log_time_ns, len(data)))
        self._batch.append(data)

    def flush(self) -> None:
        """Send the batch to the child (waits while the pipe is full)."""
        if self._batch:
            payload = b"".join(self._batch)
            self._batch.clear()
            self._send(b"M", payload)

    def set_custom(self, key: str, value: str) -> None:
        self._send(b"C", json.dumps({key: value}).encode())

    def close(self) -> None:
        """Send what is left, have the child finalise the bag, and wait for it. Safe to call
        twice."""
        if self._closed:
            return
        self._closed = True
        self.flush()
        self._send(b"X", b"")
        self._answer()
        self._pipe.close()
        try:
            code = self._proc.wait(_CLOSE_TIMEOUT_S)
        except subprocess.TimeoutExpired:
            self._proc.kill()
            raise BagError(f"{self.folder}: the bag writer did not end") from None
        if code != 0:
            raise BagError(f"{self.folder}: the bag writer process failed (exit {code})")

    def _send(self, kind: bytes, payload: bytes) -> None:
        try:
            self._pipe.write(_FRAME.pack(kind, len(payload)))
            self._pipe.write(payload)
            self._pipe.flush()
        except (BrokenPipeError, ValueError):
            raise BagError(f"{self.folder}: the bag writer process ended "
                           f"({self._proc.poll()}); see its log") from None

    def _answer(self) -> None:
        assert self._proc.stdout is not None
        line = self._proc.stdout.readline()
        if not line:
            raise BagError(f"{self.folder}: the bag writer process ended without an answer")
        reply = json.loads(line)
        if "error" in reply:
            raise BagError(reply["error"])


def _read_exactly(stream: IO[bytes], n: int) -> bytes | None:
    data = stream.read(n)
    return data if len(data) == n else None


def _serve(stdin: IO[bytes], stdout: IO[bytes]) -> int:
    def reply(obj: Mapping[str, Any]) -> None:
        stdout.write(json.dumps(obj).encode() + b"\n")
        stdout.flush()

    writer: BagWriter | None = None
    names: list[str] = []
    try:
        while (head := _read_exactly(stdin, _FRAME.size)) is not None:
            kind, length = _FRAME.unpack(head)
            payload = _read_exactly(stdin, length) if length else b""
            if payload is None:
                break  # the parent died mid-frame: keep what came whole
            if kind == b"M":
                assert writer is not None
                view, at = memoryview(payload), 0
                while at < length:
                    index, t, size = _MESSAGE.unpack_from(view, at)
                    at += _MESSAGE.size
                    writer.write(names[index], bytes(view[at:at + size]), t)
                    at += size
            elif kind == b"O":
                spec = json.loads(payload)
                try:
                    writer = BagWriter(spec["root"], spec["name"], spec["custom_data"],
                                       spec.get("compression", "zstd"))
                except BagError as exc:
                    reply({"error": str(exc)})
                    return 2
                reply({"ok": True})
            elif kind == b"T":
                assert writer is not None
                spec = json.loads(payload)
                writer.add_topic(spec["name"], spec["type_name"], QosSpec(**spec["qos"]))
                names.append(spec["name"])
            elif kind == b"C":
                assert writer is not None
                for key, value in json.loads(payload).items():
                    writer.set_custom(key, value)
            elif kind == b"X":
                if writer is not None:
                    writer.close()
                reply({"ok": True})
                return 0
            else:
                raise BagError(f"bag writer: unknown frame {kind!r}")
    finally:
        if writer is not None:
            writer.close()  # also when the parent is gone: the bag holds what it was sent
    return 0


def main() -> int:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    return _serve(sys.stdin.buffer, sys.stdout.buffer)


if __name__ == "__main__":
    sys.exit(main())
