"""Atomic file writes: a temp file beside the target, fsynced, then renamed over it."""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any


def default_mode(folder: bool = False) -> int:
    """The permissions a plainly created file (or folder) gets here (0o666, 0o777, less the
    umask): temp files are created 0o600, and a renamed temp file should not keep that."""
    mask = os.umask(0)
    os.umask(mask)
    return (0o777 if folder else 0o666) & ~mask


class PendingFile:
    """A temp file beside ``path``, for a writer that spans calls: `commit` gives it the usual
    permissions and renames it over ``path``; `discard` removes it (the old file stays)."""

    def __init__(self, path: str | os.PathLike[str]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{self.path.name}.", suffix=".tmp", dir=self.path.parent)
        os.close(fd)
        self.tmp = Path(tmp)

    def commit(self) -> Path:
        os.chmod(self.tmp, default_mode())
        os.replace(self.tmp, self.path)
        return self.path

    def discard(self) -> None:
        self.tmp.unlink(missing_ok=True)


@contextmanager
def atomic_target(path: str | os.PathLike[str]) -> Iterator[Path]:
    """A temp file beside ``path`` to write to; on success it gets the usual permissions and is
    renamed over ``path``, on failure it is removed (the old file, if any, stays untouched)."""
    pending = PendingFile(path)
    try:
        yield pending.tmp
        pending.commit()
    except BaseException:
        pending.discard()
        raise


def read_jsonl(path: str | os.PathLike[str], error: type[Exception], what: str = "JSON line") -> list[Any]:
    """The JSON value on each non-blank line of ``path`` ([] when it does not exist); a bad line
    raises ``error`` naming the file, line and column."""
    rows: list[Any] = []
    if not Path(path).exists():
        return rows
    for number, line in enumerate(Path(path).read_text(encoding="utf-8").splitlines(), 1):
        if line.strip():
            try:
                rows.append(json.loads(line))
            except json.JSONDecodeError as err:
                raise error(f"{path}:{number}:{err.colno}: not a {what} ({err.msg})") from None
    return rows


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` so that readers see the old file or the new one, never half."""
    with atomic_target(path) as tmp, open(tmp, "w", encoding="utf-8", newline="\n") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    return Path(path)
