"""Atomic file writing: results go to a temporary file in the target folder that is renamed when complete.

A reader therefore sees either the previous file or the complete new one, never a half-written file, and an error
part-way through leaves nothing behind.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_path", "staged_directory"]


@contextlib.contextmanager
def atomic_path(path):
    """Yield a temporary path beside ``path``; on success it is renamed to ``path``, on error removed."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(handle)
    temporary = Path(temporary)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(temporary, 0o666 & ~umask)  # mkstemp creates 0600; results are ordinary files
    try:
        yield temporary
        os.replace(temporary, path)
    finally:
        if temporary.exists():
            temporary.unlink()


def atomic_write_text(path, text: str) -> None:
    with atomic_path(path) as temporary:
        temporary.write_text(text, encoding="utf-8")


def atomic_write_bytes(path, data: bytes) -> None:
    with atomic_path(path) as temporary:
        temporary.write_bytes(data)


@contextlib.contextmanager
def staged_directory(directory):
    """Collect a command's output files in a staging folder; move them into ``directory`` only if all succeed.

    Yields the staging folder.  Each file is then renamed into place (a rename within one file system is atomic),
    so an error before the end leaves ``directory`` without any new file.
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    staging = Path(tempfile.mkdtemp(prefix=".lineanalog-", dir=directory))
    try:
        yield staging
        for item in sorted(staging.rglob("*")):
            if item.is_file():
                target = directory / item.relative_to(staging)
                target.parent.mkdir(parents=True, exist_ok=True)
                os.replace(item, target)
    finally:
        for item in sorted(staging.rglob("*"), reverse=True):
            item.unlink() if item.is_file() else item.rmdir()
        staging.rmdir()
