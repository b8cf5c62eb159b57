"""Atomic output files: write a temporary file beside the target, rename at the end.

An interrupted command then never leaves a file that looks complete (project rule);
``os.replace`` is atomic on POSIX and Windows when both paths are on one file system,
which a temporary file in the target's own folder guarantees.
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from .errors import InputError


def check_writable(path: str | os.PathLike[str], option: str = "-o") -> Path:
    """``path`` as a :class:`~pathlib.Path` whose folder exists and is writable.

    Call before any work so a bad ``-o`` fails in a second, not after a render.

    Raises
    ------
    InputError
        Naming ``option``, the path and why it cannot be written.
    """
    p = Path(path)
    if p.is_dir():
        raise InputError(f"{option} {str(p)!r}: is a folder, expected a file path")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise InputError(f"{option} {str(p)!r}: folder {str(folder)!r} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{option} {str(p)!r}: folder {str(folder)!r} is not writable")
    if p.exists() and not os.access(p, os.W_OK):
        raise InputError(f"{option} {str(p)!r}: file exists and is not writable")
    return p


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path beside ``target``; on success rename it onto ``target``.

    The temporary name keeps ``target``'s suffix (writers such as imageio pick the
    format from it).  On an exception the temporary file is removed and ``target`` is
    left as it was.
    """
    target = Path(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.stem}.", suffix=f".part{target.suffix}",
                               dir=target.parent if str(target.parent) else ".")
    os.close(fd)
    tmp_path = Path(tmp)
    # mkstemp makes the file 0600; give it the mode a plain open() would (umask applies)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp_path, 0o666 & ~umask)
    try:
        yield tmp_path
        os.replace(tmp_path, target)
    except BaseException:
        with contextlib.suppress(FileNotFoundError):
            tmp_path.unlink()
        raise


def write_text_atomic(target: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``target`` atomically; returns the target path."""
    with atomic_path(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return Path(target)
