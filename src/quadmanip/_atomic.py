"""Compatibility names over :mod:`quadmanip.atomic` (the one implementation).

``export``, ``logs`` and ``viz`` were written against this small API while
:mod:`quadmanip.atomic` was being built (issue 16); new code imports
:mod:`quadmanip.atomic` directly (``check_output``, ``atomic_path``, ``write_text``).
"""

from __future__ import annotations

import os
from pathlib import Path

from .atomic import atomic_path, check_output
from .atomic import write_text as write_text_atomic
from .errors import InputError

__all__ = ["atomic_path", "check_writable", "write_text_atomic"]


def check_writable(path: str | os.PathLike[str], option: str = "-o") -> Path:
    """``path`` as a :class:`~pathlib.Path` whose folder exists and is writable.

    :func:`quadmanip.atomic.check_output` with one rule more: the folder must exist
    already (these commands write one file and do not create folders).

    Raises
    ------
    InputError
        Naming ``option``, the path and why it cannot be written.
    """
    p = Path(path)
    folder = p.parent if str(p.parent) else Path(".")
    if not p.is_dir() and not folder.is_dir():
        raise InputError(f"{option} {str(p)!r}: folder {str(folder)!r} does not exist")
    check_output(p, kind="file", what=option)
    return p
