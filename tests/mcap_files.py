"""Reading back the MCAP files manip writes: channels with their schema and message
count, and the messages of a topic decoded (protobuf from the schema the file carries,
JSON as dicts)."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader


@dataclass(frozen=True)
class Channel:
    schema: str
    encoding: str
    count: int


def channels(path: Path) -> dict[str, Channel]:
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    counts = summary.statistics.channel_message_counts
    return {c.topic: Channel(summary.schemas[c.schema_id].name, c.message_encoding, counts.get(c.id, 0))
            for c in summary.channels.values()}


def _protobuf_class(schema):
    files = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for fd in files.file:
        pool.Add(fd)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def messages(path: Path, topic: str) -> list[tuple[float, object]]:
    """``(log time in s, decoded message)`` of ``topic``, in log-time order."""
    out, classes = [], {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages(topics=[topic], log_time_order=True):
            if channel.message_encoding == "json":
                decoded = json.loads(message.data)
            else:
                cls = classes.setdefault(schema.id, _protobuf_class(schema))
                decoded = cls.FromString(message.data)
            out.append((message.log_time * 1e-9, decoded))
    return out
