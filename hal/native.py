"""The compiled build's guard: a module compiled by ``deploy/build_native.py`` must match its source.

The build compiles the stack's hot modules with mypyc, in place, and records each source's
SHA-256 in ``hal/native-build.json``.  Python loads a compiled module in preference to its
``.py``, so a source edited after the build would silently not run; this check (made when
``hal`` is first imported, before any compiled module loads, since they all load their
shared library from ``hal``) refuses that with the command that fixes it.  Without the
record (the usual, pure-Python install) it costs one ``os.path.exists``.
"""
from __future__ import annotations

import hashlib
import json
import os

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
MANIFEST = os.path.join(ROOT, "hal", "native-build.json")


def source_digest(path: str) -> str:
    with open(path, "rb") as f:
        return hashlib.sha256(f.read()).hexdigest()


def stale_modules(manifest_path: str = MANIFEST) -> list[str]:
    """Sources (relative paths) that differ from, or are missing since, the compiled build."""
    if not os.path.exists(manifest_path):
        return []
    with open(manifest_path, encoding="utf-8") as f:
        built = json.load(f)["sources"]
    stale = []
    for rel, digest in built.items():
        path = os.path.join(ROOT, rel)
        if not os.path.exists(path) or source_digest(path) != digest:
            stale.append(rel)
    return stale


def native_build() -> bool:
    """Whether the compiled build is in place (the guard has checked it matches its sources)."""
    return os.path.exists(MANIFEST)


def check_native_build(manifest_path: str = MANIFEST) -> None:
    stale = stale_modules(manifest_path)
    if stale:
        raise ImportError(f"compiled modules older than their source: {', '.join(stale)}; "
                          f"run `python deploy/build_native.py` to rebuild them, or "
                          f"`python deploy/build_native.py --clean` for pure Python")
