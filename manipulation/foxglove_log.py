"""An MCAP file of Foxglove messages, written atomically, that Foxglove opens with no
configuration.

Messages use the Foxglove SDK's own schemas (``foxglove.messages``), protobuf-encoded,
each channel carrying its schema's descriptor: Foxglove recognizes a channel by the
schema name (``foxglove.FrameTransforms``, ``foxglove.JointStates``, ...), and protobuf
keeps images and meshes as raw bytes where JSON would need base64. Data of our own
(task errors, segments) goes on JSON channels with a JSON Schema, which Foxglove's Raw
Message, Plot and State Transitions panels read.

Times are simulated (or planned) seconds from the start; they are written as
nanoseconds since the epoch (the file's timeline starts at 1970-01-01 00:00:00)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pinocchio as pin

from manipulation.io import AtomicFile

WORLD = "world"


def nanoseconds(t: float) -> int:
    return int(round(t * 1e9))


def timestamp(t: float):
    from foxglove.messages import Timestamp

    ns = nanoseconds(t)
    return Timestamp(sec=ns // 1_000_000_000, nsec=ns % 1_000_000_000)


def _vector_quaternion(M: pin.SE3):
    from foxglove.messages import Quaternion, Vector3

    x, y, z, w = pin.Quaternion(M.rotation).coeffs()
    p = M.translation
    return (Vector3(x=float(p[0]), y=float(p[1]), z=float(p[2])),
            Quaternion(x=float(x), y=float(y), z=float(z), w=float(w)))


def pose_message(M: pin.SE3):
    from foxglove.messages import Pose

    position, orientation = _vector_quaternion(M)
    return Pose(position=position, orientation=orientation)


def frame_transforms(t: float, poses: dict[str, pin.SE3], parent: str = WORLD):
    """``foxglove.FrameTransforms``: ``parent -> name`` for every ``name: pose``."""
    from foxglove.messages import FrameTransform, FrameTransforms

    stamp = timestamp(t)
    out = []
    for name, M in poses.items():
        translation, rotation = _vector_quaternion(M)
        out.append(FrameTransform(timestamp=stamp, parent_frame_id=parent, child_frame_id=name,
                                  translation=translation, rotation=rotation))
    return FrameTransforms(transforms=out)


def joint_states(t: float, names: list[str], positions: np.ndarray, velocities: np.ndarray | None = None):
    """``foxglove.JointStates`` of ``names`` (rad or m, rad/s or m/s)."""
    from foxglove.messages import JointState, JointStates

    v = np.zeros(len(names)) if velocities is None else velocities
    return JointStates(timestamp=timestamp(t), joints=[JointState(name=n, position=float(q), velocity=float(dq))
                                                       for n, q, dq in zip(names, positions, v)])


class McapLog:
    """An MCAP file being written into a temporary beside ``path``: :meth:`log` a
    Foxglove message, :meth:`log_json` an object on a JSON channel; :meth:`close` moves
    the finished file onto ``path`` (``keep``) or removes it. As a context manager it
    keeps the file only when the block ends without an exception (Ctrl-C included)."""

    def __init__(self, path: str | Path, profile: str = "") -> None:
        from mcap.writer import Writer

        self._file = AtomicFile(path, suffix=".mcap")
        self._stream = open(self._file.tmp, "wb")
        self._writer = Writer(self._stream)
        self._writer.start(profile=profile, library="manip")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence: dict[int, int] = {}
        self.messages = 0

    @property
    def path(self) -> Path:
        return self._file.path

    def _channel(self, topic: str, schema_name: str, schema_encoding: str, schema_data: bytes, encoding: str) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            schema = self._schemas.get(schema_name)
            if schema is None:
                schema = self._schemas[schema_name] = self._writer.register_schema(schema_name, schema_encoding, schema_data)
            channel = self._channels[topic] = self._writer.register_channel(topic, encoding, schema)
        return channel

    def _add(self, channel: int, t: float, data: bytes) -> None:
        seq = self._sequence.get(channel, 0)
        self._sequence[channel] = seq + 1
        ns = nanoseconds(t)
        self._writer.add_message(channel, log_time=ns, data=data, publish_time=ns, sequence=seq)
        self.messages += 1

    def log(self, topic: str, message, t: float) -> None:
        """A message of the Foxglove SDK (``foxglove.messages.*``) on ``topic`` at ``t`` s."""
        schema = type(message).get_schema()
        channel = self._channel(topic, schema.name, schema.encoding, bytes(schema.data), schema.encoding)
        self._add(channel, t, message.encode())

    def log_json(self, topic: str, schema_name: str, schema: dict, obj: dict, t: float) -> None:
        """``obj`` as JSON on ``topic`` at ``t`` s, its channel described by the JSON Schema ``schema``."""
        channel = self._channel(topic, schema_name, "jsonschema", json.dumps(schema).encode(), "json")
        self._add(channel, t, json.dumps(jsonable(obj), allow_nan=False).encode())

    def close(self, keep: bool = True) -> None:
        try:
            if keep:
                self._writer.finish()  # the summary and index Foxglove seeks with
        except BaseException:
            keep = False
            raise
        finally:
            self._stream.close()
            self._file.commit() if keep else self._file.discard()

    def __enter__(self) -> "McapLog":
        return self

    def __exit__(self, kind, value, tb) -> None:
        self.close(keep=kind is None)


def jsonable(obj):
    """``obj`` with numpy numbers as Python ones and NaN or infinities (an error not
    defined at that step) as ``None``: strict JSON."""
    if isinstance(obj, dict):
        return {k: jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        return float(obj) if np.isfinite(obj) else None
    return obj


def json_schema(title: str, properties: dict[str, dict]) -> dict:
    """A JSON Schema object of ``properties`` (all required)."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": title, "type": "object",
            "properties": properties, "required": sorted(properties)}
