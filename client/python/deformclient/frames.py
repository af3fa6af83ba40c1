"""The client's copy of an Edit stream's integer grid state, kept as the C++ EditClient keeps
it (client/client.cpp, EditClient::apply): frames carry grid integers q (position = origin +
step * q), keyframes absolute, deltas as differences to a recent frame (or to the
extrapolation 2 * base - previous), and every frame the checksum of the whole state after it.
Draco payloads are decoded by the project's own decoder (deformclient._codec); the arithmetic
on the integers is numpy's, on int32 like the server's."""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass, field
from typing import Optional

import numpy as np

from deform.v1 import deform_pb2 as pb

from . import _codec
from ._records import Record, enum_name, to_record

__all__ = ["GridState", "Frame"]

# Frames a delta may name as its base: the C++ client keeps 6 too.
_HISTORY = 6


@dataclass
class Frame:
    """One applied Edit frame. `state` is the grid integers after it (int32, one row per vertex,
    read-only); `positions` the positions they stand for (float64, origin + step * q).
    `checksum_ok` is False when the frame could not be applied or its checksum did not match
    the state computed here (the server then sends a keyframe); `state` is then the last good
    state. `kind` and `codec` are names ("keyframe", "delta_sparse"; "draco", "raw_float32"),
    `stats` the server's SolveStats as a Record."""

    frame_id: int
    base_frame_id: int         # deltas: the frame they apply to
    prediction_frame_id: int   # non-zero: deltas apply to 2 * state(base) - state(this id)
    sequence: int
    kind: str
    codec: str
    checksum: int
    checksum_ok: bool
    refinement: bool
    vertex_count: int
    payload_bytes: int
    parts: int                 # Draco point clouds the payload came in (payload_parts or 1)
    client_time_ns: int
    stats: Record
    state: np.ndarray = field(repr=False)
    origin: np.ndarray = field(repr=False)
    step: float = field(repr=False)

    @property
    def positions(self) -> np.ndarray:
        """The state as positions: origin + step * q, float64, shape (vertex_count, 3)."""
        return self.origin + self.step * self.state


class GridState:
    """The integer state of one Edit stream: apply() each frame in order."""

    def __init__(self, vertex_count: int, origin, step: float):
        """A state of `vertex_count` vertices at the grid's origin (all integers 0), on the grid
        `origin` (3 numbers) + `step` * q."""
        self.vertex_count = int(vertex_count)
        self.origin = np.asarray(origin, dtype=np.float64).reshape(3)
        self.step = float(step)
        self.state = np.zeros((self.vertex_count, 3), dtype=np.int32)
        self.state.flags.writeable = False
        self.last_frame_id = 0
        self._history: "OrderedDict[int, np.ndarray]" = OrderedDict()

    def resume(self, frame_id: int, state: np.ndarray):
        """Continues from a state held before (a resumed stream: Attached.resumed)."""
        state = np.array(state, dtype=np.int32).reshape(self.vertex_count, 3)
        state.flags.writeable = False
        self.state = state
        self.last_frame_id = int(frame_id)
        self._history.clear()
        self._history[self.last_frame_id] = state

    def checksum(self) -> int:
        """The checksum of the current state (as Frame.checksum)."""
        return _codec.state_checksum(self.state)

    @staticmethod
    def checksum_of(state) -> int:
        """The checksum of any grid state (int32, x y z per vertex), as Frame.checksum."""
        return _codec.state_checksum(np.ascontiguousarray(state, dtype=np.int32))

    def apply(self, frame: "pb.Frame") -> bool:
        """Applies a frame (a deform.v1 Frame message). Returns True when the resulting state's
        checksum equals the frame's; otherwise the state stays as it was and False tells the
        caller to report the mismatch (Ack with another checksum, as EditClient does)."""
        state = self._decode(frame)
        if state is None or _codec.state_checksum(state) != frame.checksum:
            return False
        state.flags.writeable = False
        self.state = state
        self.last_frame_id = frame.frame_id
        self._history[frame.frame_id] = state
        while len(self._history) > _HISTORY:
            self._history.popitem(last=False)
        return True

    def _decode(self, frame) -> Optional[np.ndarray]:
        """The state after `frame` as a new (n, 3) int32 array, or None when it cannot be made
        (wrong vertex count, unknown base, undecodable payload)."""
        n = self.vertex_count
        if frame.vertex_count != n:
            return None
        raw = frame.codec == pb.CODEC_RAW_FLOAT32
        base = None
        if frame.kind != pb.Frame.KIND_KEYFRAME and not raw:
            base = self._history.get(frame.base_frame_id)
            if base is None:
                return None  # no longer held: the failed checksum asks for a keyframe
            if frame.prediction_frame_id != 0:
                previous = self._history.get(frame.prediction_frame_id)
                if previous is None:
                    return None
                base = 2 * base - previous  # int32, as the server extrapolates
        if raw:
            if len(frame.payload) != 12 * n:
                return None
            f = np.frombuffer(frame.payload, dtype="<f4").reshape(n, 3).astype(np.float64)
            # (f - origin) / step rounded half to even, as std::nearbyint does.
            return np.rint((f - self.origin) * (1.0 / self.step)).astype(np.int32)
        parts = list(frame.payload_parts) or ([frame.payload] if frame.payload else [])
        try:
            if frame.kind == pb.Frame.KIND_KEYFRAME:
                if not parts:
                    return None
                return _codec.decode_points(parts, n).reshape(n, 3)
            if frame.kind == pb.Frame.KIND_DELTA_DENSE:
                if not parts:
                    return None
                return base + _codec.decode_points(parts, n).reshape(n, 3)
            if frame.kind == pb.Frame.KIND_DELTA_SPARSE:
                state = base.copy()
                if parts:  # no parts: nothing changed
                    ids, values = _codec.decode_sparse(parts, n)
                    state[ids] += values.reshape(-1, 3)  # ids are distinct (increasing)
                return state
        except _codec.FrameError:
            return None
        return None

    def frame(self, message, ok: bool) -> Frame:
        """The Frame object of an applied message (ok: what apply() returned)."""
        return Frame(frame_id=message.frame_id, base_frame_id=message.base_frame_id,
                     prediction_frame_id=message.prediction_frame_id, sequence=message.sequence,
                     kind=enum_name(pb.Frame.Kind.DESCRIPTOR, message.kind),
                     codec=enum_name(pb.Codec.DESCRIPTOR, message.codec),
                     checksum=message.checksum, checksum_ok=ok, refinement=message.refinement,
                     vertex_count=message.vertex_count,
                     payload_bytes=len(message.payload) + sum(len(p) for p in message.payload_parts),
                     parts=len(message.payload_parts) or (1 if message.payload else 0),
                     client_time_ns=message.client_time_ns, stats=to_record(message.stats),
                     state=self.state, origin=self.origin, step=self.step)
