"""Write output files atomically: a temporary file in the target directory, then a rename.

A command that fails half-way, or is interrupted, never leaves a truncated
output file behind, and an existing file is replaced only by a complete one.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from pushr.util.errors import FieldError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _prepare(path: str | os.PathLike[str], field: str) -> Path:
    target = Path(path)
    if target.is_dir():
        raise FieldError(field, f"'{target}' is a directory, expected a file path")
    try:
        target.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise FieldError(field, f"cannot create directory '{target.parent}': {exc.strerror or exc}") from None
    return target


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike[str], field: str = "output") -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it onto ``path``.

    The temporary name keeps the target's suffix so that tools choosing a
    format by extension (matplotlib) behave as for the real name.
    """
    target = _prepare(path, field)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix or ".tmp", dir=target.parent)
    except OSError as exc:
        raise FieldError(field, f"cannot write to '{target.parent}': {exc.strerror or exc}") from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the file normal permissions
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def write_text(path: str | os.PathLike[str], text: str, field: str = "output") -> Path:
    """Atomically write ``text`` (UTF-8) to ``path``; returns the path."""
    with atomic_path(path, field) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(path)


def check_writable(path: str | os.PathLike[str], field: str = "output") -> Path:
    """Check, without writing anything, that :func:`atomic_path` could write ``path``: it is not a directory, and
    its nearest existing ancestor is a directory this process may write to.  A :class:`FieldError` otherwise;
    for commands that check their outputs before long work."""
    target = Path(path)
    if target.is_dir():
        raise FieldError(field, f"'{target}' is a directory, expected a file path")
    ancestor = target.absolute().parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if not ancestor.is_dir():
        raise FieldError(field, f"cannot create directory '{target.parent}': '{ancestor}' is not a directory")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise FieldError(field, f"cannot write to '{ancestor}': permission denied")
    return target
