"""High-rate binary control log with size-based rotation, and its reader.

File layout (little endian)::

    b"USVLOG1\\n"                                  magic
    record*:  kind (1 byte)  length (uint16)  payload
      kind b"F": JSON {"fields": [...]}          the columns of the following R records
      kind b"R": float64 * len(fields)            one row (NaN where a value is absent)
      kind b"E": JSON {"t": s, "kind": str, "detail": str}   an event

Each file is self-describing (starts with its F record), so every rotated file reads on
its own.  A file cut short (power loss) reads up to its last complete record.  Files are
``control-NNNN.usvlog`` in the log directory; a new run starts a new number, the oldest
files beyond ``max_files`` are deleted.
"""
from __future__ import annotations

import json
import os
import re
import struct
from dataclasses import dataclass, field
from typing import BinaryIO, Iterable

MAGIC = b"USVLOG1\n"
_HEADER = struct.Struct("<cH")
FILE_RE = re.compile(r"^control-(\d{4,})\.usvlog$")


@dataclass(frozen=True, slots=True)
class Event:
    t_s: float
    kind: str        # "mode" | "failsafe" | "health" | "arming" | "param" | "error" | "test"
    detail: str


class ControlLog:
    """Writer.  ``write(row)`` takes one float per field, in the order of ``fields``."""

    def __init__(self, directory: str, fields: Iterable[str], max_bytes: int = 20_000_000,
                 max_files: int = 20) -> None:
        self.directory = directory
        self.fields = tuple(fields)
        self.max_bytes = max_bytes
        self.max_files = max_files
        self._row_size = 8 * len(self.fields)
        if self._row_size > 0xFFFF:
            raise ValueError(f"control log: {len(self.fields)} fields do not fit one record")
        self._row = struct.Struct(f"<cH{len(self.fields)}d")   # an R record: header and row
        os.makedirs(directory, exist_ok=True)
        self._index = max((int(m.group(1)) for m in map(FILE_RE.match, os.listdir(directory))
                           if m), default=0)
        self._stream: BinaryIO | None = None
        self._size = 0
        self.rows_written = 0
        self.path = ""
        self._open_next()

    def _open_next(self) -> None:
        if self._stream is not None:
            self._stream.close()
        self._index += 1
        self.path = os.path.join(self.directory, f"control-{self._index:04d}.usvlog")
        self._stream = open(self.path, "wb")
        self._size = 0
        self._put(MAGIC)
        self._record(b"F", json.dumps({"fields": self.fields}).encode())
        self._prune()

    def _prune(self) -> None:
        for path in log_files(self.directory)[:-self.max_files]:
            os.unlink(path)

    def _put(self, data: bytes) -> None:
        self._stream.write(data)
        self._size += len(data)

    def _record(self, kind: bytes, payload: bytes) -> None:
        self._put(_HEADER.pack(kind, len(payload)) + payload)

    def write(self, row: Iterable[float]) -> None:
        if self._size >= self.max_bytes:
            self._open_next()
        self._put(self._row.pack(b"R", self._row_size, *row))
        self.rows_written += 1

    def event(self, event: Event) -> None:
        payload = {"t": event.t_s, "kind": event.kind, "detail": event.detail}
        self._record(b"E", json.dumps(payload).encode())

    def flush(self) -> None:
        if self._stream is not None:
            self._stream.flush()

    def close(self) -> None:
        if self._stream is not None:
            self._stream.close()
            self._stream = None


@dataclass
class LogData:
    """Contents of one or more log files: columns by name, events, and a truncation note."""

    fields: tuple[str, ...] = ()
    rows: list[tuple[float, ...]] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
    truncated: bool = False

    def column(self, name: str) -> list[float]:
        i = self.fields.index(name)
        return [row[i] for row in self.rows]


class LogFormatError(ValueError):
    """Not a control log (bad magic) or a record that does not parse."""


def read_log(paths: str | Iterable[str]) -> LogData:
    """Read files in order (e.g. the rotated pieces of one run) into one LogData."""
    data = LogData()
    for path in [paths] if isinstance(paths, str) else paths:
        _read_one(path, data)
    return data


def _read_one(path: str, data: LogData) -> None:
    with open(path, "rb") as stream:
        blob = stream.read()
    if not blob.startswith(MAGIC):
        raise LogFormatError(f"{path}: not a usv control log (bad magic)")
    pos = len(MAGIC)
    row = None
    while pos < len(blob):
        if pos + _HEADER.size > len(blob):
            data.truncated = True
            break
        kind, length = _HEADER.unpack_from(blob, pos)
        start, pos = pos + _HEADER.size, pos + _HEADER.size + length
        if pos > len(blob):
            data.truncated = True
            break
        payload = blob[start:pos]
        if kind == b"R" and row is not None and length == row.size:
            data.rows.append(row.unpack(payload))
        elif kind == b"F":
            fields = tuple(json.loads(payload)["fields"])
            if data.fields and fields != data.fields:
                raise LogFormatError(f"{path}: columns differ from the previous file")
            data.fields = fields
            row = struct.Struct(f"<{len(fields)}d")
        elif kind == b"E":
            event = json.loads(payload)
            data.events.append(Event(event["t"], event["kind"], event["detail"]))
        else:
            raise LogFormatError(f"{path}: bad record {kind!r} of {length} bytes at byte {start}")


def log_files(directory: str) -> list[str]:
    """The control logs of a directory, oldest first."""
    numbered = sorted((int(m.group(1)), name) for name in os.listdir(directory)
                      if (m := FILE_RE.match(name)))
    return [os.path.join(directory, name) for _, name in numbered]
