"""Write output files atomically: a temporary file in the target directory, flushed to disk, then a rename.

A command that fails half-way, or is interrupted, never leaves a truncated
output file behind, and an existing file is replaced only by a complete one.
"""

from __future__ import annotations

import contextlib
import os
import secrets
from collections.abc import Iterator
from pathlib import Path

from pushr.util.errors import FieldError


def _create_temporary(target: Path) -> Path:
    """A new empty file beside ``target`` with a random name that keeps its suffix, created with mode 0666 less
    the process umask, which the kernel applies (:func:`tempfile.mkstemp` makes 0600, and reading the umask means
    setting it, process-wide, for a moment: not safe with threads)."""
    for _ in range(100):
        name = target.parent / f".{target.name}.{secrets.token_hex(6)}{target.suffix or '.tmp'}"
        try:
            fd = os.open(name, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
        except FileExistsError:
            continue
        os.close(fd)
        return name
    raise FileExistsError(f"no free temporary name beside {target}")


def _fsync(path: Path) -> None:
    """Flush ``path``'s data to the disk before it is renamed into place (else a power cut after the rename can
    leave an empty file under the final name), then the directory entry of the rename itself."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_directory(directory: Path) -> None:
    with contextlib.suppress(OSError):  # not every file system lets a directory be opened or synced
        fd = os.open(directory, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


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
        tmp = _create_temporary(target)
    except OSError as exc:
        raise FieldError(field, f"cannot write to '{target.parent}': {exc.strerror or exc}") from None
    try:
        yield tmp
        _fsync(tmp)
        os.replace(tmp, target)
        _fsync_directory(target.parent)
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
