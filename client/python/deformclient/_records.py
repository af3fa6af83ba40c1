"""Responses as plain Python objects: protobuf messages become Records (attributes named as the
proto's fields), enums their names in lower case without the enum's prefix (SessionInfo.State
STATE_READY -> "ready", Frame.Kind KIND_DELTA_SPARSE -> "delta_sparse"), maps dicts, repeated
doubles numpy arrays, other repeated fields lists, and unset optional or oneof fields None."""

from __future__ import annotations

import re
import types
from typing import Optional, Union

import numpy as np
from google.protobuf.descriptor import EnumDescriptor, FieldDescriptor

__all__ = ["Record", "to_record", "enum_name", "packed_doubles"]


class Record(types.SimpleNamespace):
    """A response message as Python values (see the module's docstring for the mapping)."""


def _prefix(enum: EnumDescriptor) -> str:
    """The prefix protobuf style puts on an enum's values: MeshFormat -> "MESH_FORMAT_"."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", enum.name).upper() + "_"


def enum_name(enum: EnumDescriptor, number: int) -> Union[str, int]:
    """The name of value `number` of `enum`, lower case without the enum's prefix; the number
    itself when this client does not know it (a newer server)."""
    value = enum.values_by_number.get(number)
    if value is None:
        return number
    name = value.name
    prefix = _prefix(enum)
    if name.startswith(prefix):
        name = name[len(prefix):]
    return name.lower()


def _single(field: FieldDescriptor, value):
    if field.enum_type is not None:
        return enum_name(field.enum_type, value)
    if field.message_type is not None:
        return to_record(value)
    return value


def to_record(message) -> Record:
    """Converts a protobuf message (recursively) into a Record."""
    out = {}
    for field in message.DESCRIPTOR.fields:
        value = getattr(message, field.name)
        if field.message_type is not None and field.message_type.GetOptions().map_entry:
            value_field = field.message_type.fields_by_name["value"]
            out[field.name] = {k: _single(value_field, v) for k, v in value.items()}
        elif field.label == FieldDescriptor.LABEL_REPEATED:
            if field.type in (FieldDescriptor.TYPE_DOUBLE, FieldDescriptor.TYPE_FLOAT):
                out[field.name] = np.array(value, dtype=np.float64)
            else:
                out[field.name] = [_single(field, v) for v in value]
        elif (field.message_type is not None or field.containing_oneof is not None) and \
                not message.HasField(field.name):
            out[field.name] = None  # an absent message, oneof member or proto3 optional
        else:
            out[field.name] = _single(field, value)
    return Record(**out)


def _varint(data: memoryview, pos: int):
    result = shift = 0
    while True:
        if pos >= len(data):
            raise ValueError("truncated varint")
        b = data[pos]
        pos += 1
        result |= (b & 0x7F) << shift
        if not b & 0x80:
            return result, pos
        shift += 7


def packed_doubles(data: bytes, field_number: int) -> Optional[np.ndarray]:
    """The values of a packed `repeated double` field at the top level of a serialized message,
    as one float64 array made with np.frombuffer (no Python float per value); None when the
    field is not (only) packed, and the caller then reads the parsed message instead. Skips the
    other fields by their wire type; several packed runs of the field are concatenated, as
    protobuf parsers do."""
    view = memoryview(data)
    runs = []
    pos = 0
    while pos < len(view):
        key, pos = _varint(view, pos)
        number, wire = key >> 3, key & 7
        if wire == 0:
            _, pos = _varint(view, pos)
        elif wire == 1:
            if number == field_number:
                return None  # unpacked doubles: let protobuf read them
            pos += 8
        elif wire == 2:
            length, pos = _varint(view, pos)
            if number == field_number:
                runs.append(view[pos:pos + length])
            pos += length
        elif wire == 5:
            pos += 4
        else:
            return None  # groups (never in proto3): let protobuf read the message
    if not runs:
        return np.zeros(0, dtype=np.float64)
    joined = runs[0] if len(runs) == 1 else b"".join(runs)
    return np.frombuffer(joined, dtype="<f8")
