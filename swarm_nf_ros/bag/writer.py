"""A rosbag2 bag (folder + MCAP file + metadata.yaml).

Layout: ``<root>/<name>/<name>_0.mcap`` and ``<root>/<name>/metadata.yaml`` (rosbag2 version 9),
MCAP profile ``ros2``, schemas ``pkg/msg/Type`` in ``ros2msg`` with every dependency, channels
``cdr`` with ``offered_qos_profiles`` and ``topic_type_hash`` metadata, and a copy of the
metadata in an MCAP metadata record named ``rosbag2`` (as rosbag2's MCAP plugin writes).

The MCAP file is written by :class:`swarm_nf_ros.bag.mcap_file.McapFile`, a lean writer for
the recorder's hot path (the ``mcap`` library reads the bags back). Crash safety: messages go
into chunks of at most :data:`CHUNK_SIZE` bytes, each handed to the OS as it fills; a SIGKILL
loses at most the chunk being filled, and :func:`swarm_nf_ros.bag.reader.recover` rebuilds a
valid bag from what is on disk. Chunks are compressed with zstd by default (``compression``:
zstd, lz4 or none), as rosbag2's MCAP writer compresses them.

:class:`BagSink` is what the recorder needs of a writer: :class:`BagWriter` here, or
:class:`swarm_nf_ros.bag.writer_process.BagWriterProcess`, which writes from a child process.
"""

from __future__ import annotations

import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from types import TracebackType
from typing import Any, BinaryIO, Protocol

import yaml

from swarm_nf_ros import __version__
from swarm_nf_ros.bag.mcap_file import CHUNK_SIZE, COMPRESSIONS, Compression, McapFile
from swarm_nf_ros.bag.msgdefs import definition_text, type_hash
from swarm_nf_ros.errors import SwarmNfError

__all__ = ["CHUNK_SIZE", "COMPRESSIONS", "BagError", "Compression", "BagSink", "BagWriter", "QosSpec", "metadata_yaml"]


class BagError(SwarmNfError):
    """A bag cannot be written or read."""


@dataclass(frozen=True)
class QosSpec:
    """An offered QoS profile in the words of rosbag2's metadata (version 9)."""

    history: str = "keep_last"
    depth: int = 10
    reliability: str = "reliable"
    durability: str = "volatile"

    def as_dict(self) -> dict[str, Any]:
        zero = {"sec": 0, "nsec": 0}
        return {
            "history": self.history,
            "depth": self.depth,
            "reliability": self.reliability,
            "durability": self.durability,
            "deadline": dict(zero),
            "lifespan": dict(zero),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(zero),
            "avoid_ros_namespace_conventions": False,
        }


class BagSink(Protocol):
    """A bag being written: topics registered first, then serialized messages; closed once.

    ``write`` may only queue a message; ``flush`` hands everything queued on (the recorder
    calls it after each batch); ``close`` writes what is left and finalises the bag, and is
    safe to call twice."""

    @property
    def folder(self) -> Path:
        """The bag's folder: ``<root>/<name>``."""

    def add_topic(self, name: str, type_name: str, qos: QosSpec) -> None: ...

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None: ...

    def flush(self) -> None: ...

    def set_custom(self, key: str, value: str) -> None:
        """Add to the custom data of the bag's metadata (written at close)."""

    def close(self) -> None: ...


@dataclass
class _Topic:
    name: str
    type: str
    qos: QosSpec
    channel_id: int
    count: int = 0


def metadata_yaml(info: Mapping[str, Any]) -> str:
    return yaml.safe_dump({"rosbag2_bagfile_information": dict(info)}, sort_keys=False)


class BagWriter:
    """Write one bag; a context manager. Never overwrites an existing bag."""

    def __init__(self, root: str | Path, name: str, custom_data: Mapping[str, str] | None = None,
                 compression: Compression = "zstd"):
        self.folder = Path(root) / name
        self.name = name
        if compression not in COMPRESSIONS:
            raise BagError(f"bag compression {compression!r}: must be one of "
                           f"{', '.join(COMPRESSIONS)}")
        if self.folder.exists():
            raise BagError(f"{self.folder} exists already, not overwriting")
        try:
            self.folder.mkdir(parents=True)
        except OSError as exc:
            raise BagError(f"{self.folder}: cannot create the bag folder ({exc.strerror})") from None
        self.mcap_path = self.folder / f"{name}_0.mcap"
        self._file: BinaryIO = open(self.mcap_path, "xb")  # noqa: SIM115
        self._mcap = McapFile(self._file, profile="ros2", library=f"swarm_nf_ros {__version__}",
                              compression=compression)
        # The run's description up front too, so that a bag cut short still says what it is.
        self._mcap.add_metadata("swarm_nf", dict(custom_data or {}))
        self._schemas: dict[str, int] = {}
        self._topics: dict[str, _Topic] = {}
        self._custom = dict(custom_data or {})
        self._closed = False

    def add_topic(self, name: str, type_name: str, qos: QosSpec) -> None:
        """Register a topic before its first message."""
        if name in self._topics:
            return
        if type_name not in self._schemas:
            self._schemas[type_name] = self._mcap.add_schema(
                name=type_name, encoding="ros2msg", data=definition_text(type_name).encode()
            )
        channel_id = self._mcap.add_channel(
            topic=name,
            message_encoding="cdr",
            schema_id=self._schemas[type_name],
            metadata={
                "offered_qos_profiles": yaml.safe_dump([qos.as_dict()], sort_keys=False),
                "topic_type_hash": type_hash(type_name),
            },
        )
        self._topics[name] = _Topic(name, type_name, qos, channel_id)

    def write(self, topic: str, data: bytes, log_time_ns: int) -> None:
        """One serialized (CDR) message, as DDS delivered it."""
        t = self._topics[topic]
        self._mcap.add_message(t.channel_id, t.count, log_time_ns, data)
        t.count += 1

    def flush(self) -> None:
        """Nothing to do: :meth:`write` has written (:class:`BagSink` asks for it)."""

    def set_custom(self, key: str, value: str) -> None:
        """Add to the custom data that :meth:`close` writes into the metadata."""
        self._custom[key] = value

    def info(self) -> dict[str, Any]:
        """rosbag2 version-9 metadata of what has been written."""
        first, last = self._mcap.time_range
        start = first or 0
        duration = max(0, last - start)
        count = sum(t.count for t in self._topics.values())
        return {
            "version": 9,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": count,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": t.name,
                        "type": t.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": [t.qos.as_dict()],
                        "type_description_hash": type_hash(t.type),
                    },
                    "message_count": t.count,
                }
                for t in self._topics.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [self.mcap_path.name],
            "files": [
                {
                    "path": self.mcap_path.name,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": count,
                }
            ],
            "custom_data": self._custom,
            "ros_distro": "jazzy",
        }

    def close(self) -> None:
        """Finish the MCAP (summary, metadata record) and write metadata.yaml atomically.
        Safe to call twice."""
        if self._closed:
            return
        self._closed = True
        info = self.info()
        self._mcap.add_metadata(
            "rosbag2", {"serialized_metadata": yaml.safe_dump(info, sort_keys=False)}
        )
        self._mcap.finish()
        os.fsync(self._file.fileno())
        self._file.close()
        fd, tmp = tempfile.mkstemp(dir=self.folder, prefix=".metadata.", suffix=".tmp")
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(metadata_yaml(info))
        os.chmod(tmp, 0o644)
        os.replace(tmp, self.folder / "metadata.yaml")

    def __enter__(self) -> BagWriter:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
