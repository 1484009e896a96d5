"""Reading bags, intact or damaged: every message that is on disk, in file order.

The reader walks the MCAP records itself (no index needed), so a bag whose recorder was killed
still yields every complete chunk; :attr:`BagReader.damage` says what was wrong.
"""

from __future__ import annotations

import struct
from collections.abc import Callable, Collection, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml
import zstandard
from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from swarm_nf_ros.bag.description import RunDescription
from swarm_nf_ros.bag.mcap_file import MAGIC
from swarm_nf_ros.bag.writer import BagError, BagWriter, QosSpec

__all__ = ["DAMAGE", "BagReader", "RawMessage", "decoded", "recover"]

DAMAGE: tuple[type[Exception], ...] = (
    McapError, EOFError, ValueError, KeyError, struct.error, zstandard.ZstdError, RuntimeError)
"""What reading a damaged file raises (a cut record, a bad CRC, a chunk that does not
decompress: lz4 raises RuntimeError)."""


@dataclass(frozen=True)
class RawMessage:
    topic: str
    type: str
    log_time: int
    data: bytes
    schema: Schema


@dataclass
class BagReader:
    """A bag folder (``metadata.yaml`` + ``*_0.mcap``) or one ``.mcap`` file."""

    path: Path
    mcap_path: Path = field(init=False)
    metadata: dict[str, Any] | None = field(init=False, default=None)
    damage: list[str] = field(init=False, default_factory=list)
    profile: str = field(init=False, default="")
    custom: dict[str, str] = field(init=False, default_factory=dict)
    """The run's description (scenario, agents, ...) from the bag's ``swarm_nf`` record."""

    def __post_init__(self) -> None:
        path = self.path
        if path.is_dir():
            files = sorted(path.glob("*.mcap"))
            if not files:
                raise BagError(f"{path}: not a bag (no .mcap file in the folder)")
            self.mcap_path = files[0]
            meta = path / "metadata.yaml"
            if not meta.is_file():
                self.damage.append(f"{path}: metadata.yaml is missing")
            else:
                try:
                    doc = yaml.safe_load(meta.read_text(encoding="utf-8"))
                    self.metadata = doc["rosbag2_bagfile_information"]
                except (yaml.YAMLError, TypeError, KeyError):
                    self.damage.append(f"{meta}: not rosbag2 metadata")
        elif path.is_file():
            self.mcap_path = path
        else:
            raise BagError(f"{path}: no such bag")
        with open(self.mcap_path, "rb") as fh:
            head = fh.read(len(MAGIC))
        if not head:
            raise BagError(f"{self.mcap_path}: empty file")
        if head != MAGIC:
            raise BagError(f"{self.mcap_path}: not an MCAP file (bad magic)")
        with open(self.mcap_path, "rb") as fh:
            fh.seek(-len(MAGIC), 2) if self.mcap_path.stat().st_size > 2 * len(MAGIC) else None
            tail = fh.read()
        self._read_description()
        if not tail.endswith(MAGIC):
            self.damage.append(f"{self.mcap_path}: truncated (no end magic); "
                               f"`swarm-nf bag recover` rebuilds it")

    def _read_description(self) -> None:
        """The ``swarm_nf`` metadata record, written before the first message."""
        with open(self.mcap_path, "rb") as fh:
            try:
                for record in StreamReader(fh, skip_magic=False).records:
                    if isinstance(record, Header):
                        self.profile = record.profile
                        if self.profile != "ros2":
                            raise BagError(
                                f"{self.mcap_path}: MCAP profile {self.profile!r}, not 'ros2'"
                            )
                    elif isinstance(record, Metadata) and record.name == "swarm_nf":
                        self.custom = dict(record.metadata)
                        return
                    if isinstance(record, Message):
                        return
            except DAMAGE:
                return

    @property
    def description(self) -> RunDescription:
        """The recorded run, from the ``swarm_nf`` record and ``metadata.yaml``'s custom data
        (which the recorder completes at close: the lost messages)."""
        meta_custom = (self.metadata or {}).get("custom_data") or {}
        return RunDescription.from_custom({**self.custom, **meta_custom})

    def messages(self) -> Iterator[RawMessage]:
        """Every message on disk, in file order; stops at the first damaged record."""
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        with open(self.mcap_path, "rb") as fh:
            reader = StreamReader(fh, skip_magic=False)
            try:
                for record in reader.records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record
                    elif isinstance(record, Channel):
                        channels[record.id] = record
                    elif isinstance(record, Message):
                        ch = channels[record.channel_id]
                        schema = schemas[ch.schema_id]
                        yield RawMessage(ch.topic, schema.name, record.log_time, record.data,
                                         schema)
            except DAMAGE as exc:
                if not any("truncated" in d for d in self.damage):
                    self.damage.append(f"{self.mcap_path}: unreadable after some records ({exc})")

    def topics(self) -> dict[str, tuple[str, QosSpec]]:
        """Topic -> (type, QoS) from the channels on disk."""
        out: dict[str, tuple[str, QosSpec]] = {}
        with open(self.mcap_path, "rb") as fh:
            try:
                schemas: dict[int, str] = {}
                for record in StreamReader(fh, skip_magic=False).records:
                    if isinstance(record, Schema):
                        schemas[record.id] = record.name
                    elif isinstance(record, Channel):
                        qos = yaml.safe_load(record.metadata.get("offered_qos_profiles", "")) or [{}]
                        q = qos[0] if isinstance(qos, list) and qos else {}
                        out[record.topic] = (
                            schemas[record.schema_id],
                            QosSpec(
                                depth=int(q.get("depth", 10)),
                                reliability=str(q.get("reliability", "reliable")),
                                durability=str(q.get("durability", "volatile")),
                            ),
                        )
            except DAMAGE:
                pass
        return out


def decoded(
    reader: BagReader, only: Collection[str] | Callable[[str], bool] | None = None
) -> Iterator[tuple[RawMessage, Any]]:
    """Messages with their decoded content (mcap_ros2's decoder, from the bag's schemas);
    with ``only`` (topic names, or a test of a topic name), messages of other topics come
    with None instead."""
    from mcap_ros2.decoder import DecoderFactory

    factory = DecoderFactory()
    decoders: dict[int, Any] = {}
    wanted: dict[str, bool] = {}
    for msg in reader.messages():
        if only is not None:
            want = wanted.get(msg.topic)
            if want is None:
                want = wanted[msg.topic] = bool(
                    only(msg.topic) if callable(only) else msg.topic in only)
            if not want:
                yield msg, None
                continue
        dec = decoders.get(msg.schema.id)
        if dec is None:
            dec = decoders[msg.schema.id] = factory.decoder_for("cdr", msg.schema)
            if dec is None:
                raise BagError(f"no decoder for {msg.type}")
        yield msg, dec(msg.data)


def recover(broken: Path, out: Path) -> tuple[Path, int]:
    """Write every readable message of ``broken`` into a new, valid bag folder ``out``."""
    reader = BagReader(broken)
    topics = reader.topics()
    messages = list(reader.messages())
    if not messages:
        raise BagError(f"{'; '.join(reader.damage) or broken}: no readable message to "
                       "recover; nothing written")
    writer = BagWriter(out.parent, out.name, custom_data=reader.custom)
    with writer:
        for topic, (type_name, qos) in topics.items():
            writer.add_topic(topic, type_name, qos)
        for msg in messages:
            writer.write(msg.topic, msg.data, msg.log_time)
    return writer.folder, len(messages)
