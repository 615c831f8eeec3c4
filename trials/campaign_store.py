"""Campaign records on disk: ``DIR/records.parquet/``, a Parquet dataset of one part file per
batch, and ``DIR/campaign.json``, the spec and the sessions that ran it.

Appending is crash-safe: a batch is written to a hidden temporary file (``.part-*.tmp``, which
Parquet readers skip), flushed to disk and renamed into place, and the directory is synced, so a
campaign killed at any moment leaves whole part files only.  ``pyarrow.parquet.read_table(DIR/
records.parquet)`` reads the dataset; :func:`read` also unifies the parts' schemas (a batch of
failed runs has no metric columns).
"""
from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq

STRING_FIELDS = {"run_id", "scenario", "controller", "guidance", "command", "status", "error", "events",
                 "condition"}


class StoreError(ValueError):
    """A campaign directory that cannot be used as asked (one line naming it)."""


def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_atomically(path: Path, write) -> None:
    tmp = path.with_name(f".{path.name}.tmp")
    write(tmp)
    with open(tmp, "rb+") as f:
        os.fsync(f.fileno())
    os.replace(tmp, path)
    _fsync_dir(path.parent)


def _table(records: list[dict]) -> pa.Table:
    """Columns in first-seen order; a column of nulls only gets its type (string or float)."""
    keys = list(dict.fromkeys(k for r in records for k in r))
    columns = {}
    for k in keys:
        values = [r.get(k) for r in records]
        array = pa.array(values)
        if array.type == pa.null():
            array = pa.array(values, type=pa.string() if k in STRING_FIELDS else pa.float64())
        columns[k] = array
    return pa.table(columns)


class Store:
    def __init__(self, directory: str | Path) -> None:
        self.dir = Path(directory)
        self.records = self.dir / "records.parquet"
        self.meta = self.dir / "campaign.json"
        self._parts = 0
        self._session = f"{time.strftime('%Y%m%dT%H%M%S')}-{os.getpid()}"

    # -- the campaign and its sessions
    def open(self, spec_table: dict, planned: int) -> dict:
        """Create or reopen the directory for this spec; StoreError if it holds another."""
        self.records.mkdir(parents=True, exist_ok=True)
        for stale in self.records.glob(".part-*.tmp"):     # a batch being written when killed
            stale.unlink()
        meta = self.read_meta()
        spec = json.loads(json.dumps(spec_table, default=str))
        if meta is None:
            meta = {"spec": spec, "planned": planned, "sessions": []}
            self.write_meta(meta)
        elif meta["spec"] != spec:
            raise StoreError(f"{self.dir} holds the records of another spec (see {self.meta}); use another --out")
        return meta

    def read_meta(self) -> dict | None:
        try:
            return json.loads(self.meta.read_text())
        except FileNotFoundError:
            return None
        except (OSError, ValueError) as exc:
            raise StoreError(f"{self.meta}: unreadable ({exc})") from None

    def write_meta(self, meta: dict) -> None:
        self.dir.mkdir(parents=True, exist_ok=True)
        _write_atomically(self.meta, lambda p: p.write_text(json.dumps(meta, indent=2) + "\n"))

    # -- records
    def parts(self) -> list[Path]:
        return sorted(self.records.glob("part-*.parquet")) if self.records.is_dir() else []

    def recorded_ids(self) -> set[str]:
        ids: set[str] = set()
        for part in self.parts():
            ids.update(self._read(part, ["run_id"]).column("run_id").to_pylist())
        return ids

    def append(self, records: list[dict]) -> Path:
        """One part file holding ``records``, in place only once it is whole on disk."""
        self._parts += 1
        path = self.records / f"part-{self._session}-{self._parts:05d}.parquet"
        _write_atomically(path, lambda p: pq.write_table(_table(records), p))
        return path

    def read(self) -> list[dict]:
        """Every record (one dict per run)."""
        tables = [self._read(p) for p in self.parts()]
        if not tables:
            return []
        return pa.concat_tables(tables, promote_options="permissive").to_pylist()

    @staticmethod
    def _read(part: Path, columns: list[str] | None = None) -> pa.Table:
        try:
            return pq.read_table(part, columns=columns)
        except (OSError, pa.ArrowException) as exc:
            raise StoreError(f"{part}: unreadable Parquet part ({exc}); move it aside to run its runs again") from None
