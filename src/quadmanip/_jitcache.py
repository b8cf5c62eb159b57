"""Package-wide guard against stale or unusable numba caches.

``@njit(cache=True)`` invalidates a module's cached machine code only when *that*
source file changes, yet compiled callers embed the kernels and layout constants of
other modules (the simulation loop inlines the controllers, dynamics and
allocation).  Editing one module could then leave another running stale code.

:func:`drop_stale_caches` runs once at ``import quadmanip`` (about 1 ms plus the
numba import the package needs anyway):

* it hashes every source file of the package and, wherever numba may keep this
  package's caches -- ``__pycache__`` beside the sources, ``$NUMBA_CACHE_DIR``
  (numba's ``UserProvidedCacheLocator``) and the user-wide ``~/.cache/numba`` used
  when the install is read-only -- deletes the cache files (``*.nbi``, ``*.nbc``)
  if the hash differs from the one recorded there at the last import;
* if numba would find no writable cache location for the package (a read-only
  install used by another user, a read-only ``$NUMBA_CACHE_DIR`` and HOME), or the
  location it would use holds stale caches that cannot be deleted, numba is
  pointed at a fresh temporary cache folder for this process, with one
  :class:`~quadmanip.errors.QuadmanipWarning` (compiled code is then not reused
  by the next process).

numba writes its cache files through a temporary file and a rename, so a run
interrupted during compilation (Ctrl-C) leaves no corrupt cache.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import warnings
from pathlib import Path

_STAMP = "quadmanip-sources.sha256"
_PATTERNS = ("*.nbi", "*.nbc")
#: Set when this process had to fall back to a temporary cache (for tests and messages).
FALLBACK_DIR: str | None = None


def _digest(root: Path) -> str | None:
    digest = hashlib.sha256()
    try:
        for f in sorted(root.rglob("*.py")):
            digest.update(str(f.relative_to(root)).encode())
            digest.update(f.read_bytes())
    except OSError:
        return None
    return digest.hexdigest()


def _bases(root: Path) -> dict[str, tuple[Path, list[Path]]]:
    """For each numba cache location kind: (stamp file, cache folders of the package)."""
    from numba.core import config
    from numba.core.caching import UserWideCacheLocator, _CacheLocator

    dirs = sorted({f.parent for f in root.rglob("*.py")})
    sub = _CacheLocator.get_suitable_cache_subpath
    out: dict[str, tuple[Path, list[Path]]] = {
        "in-tree": (root / "__pycache__" / _STAMP, [d / "__pycache__" for d in dirs])}
    if config.CACHE_DIR:
        base = Path(config.CACHE_DIR)
        out["NUMBA_CACHE_DIR"] = (base / sub(str(root / "x.py")) / _STAMP,
                                  [base / sub(str(d / "x.py")) for d in dirs])
    try:
        from numba.misc.appdirs import AppDirs

        user = Path(AppDirs(appname="numba", appauthor=False).user_cache_dir)
    except Exception:  # noqa: BLE001 - appdirs is numba-internal; absent: nothing to guard
        user = None
    if user is not None and UserWideCacheLocator is not None:
        out["user-wide"] = (user / sub(str(root / "x.py")) / _STAMP,
                            [user / sub(str(d / "x.py")) for d in dirs])
    return out


def _refresh(stamp: Path, folders: list[Path], new: str, used: bool) -> bool | None:
    """Delete stale caches under ``folders``; True: deleted, False: up to date,
    None: stale and not deletable.  ``used``: numba will cache here (the stamp is
    then written even before the first cache file, so the next import keeps them)."""
    try:
        if stamp.read_text() == new:
            return False
    except OSError:
        pass
    existing = [d for d in folders if d.is_dir()]
    if not existing and not used:
        return False  # nothing cached here
    try:
        for d in existing:
            for pattern in _PATTERNS:
                for f in d.glob(pattern):
                    f.unlink(missing_ok=True)
        stamp.parent.mkdir(parents=True, exist_ok=True)
        stamp.write_text(new)
    except OSError:
        has_cache = any(any(d.glob("*.nbi")) for d in existing)
        return None if has_cache else False
    return True


def _locator_kind(root: Path) -> str | None:
    """Which location numba would cache this package's functions in (None: none)."""
    from numba.core.caching import (
        InTreeCacheLocator,
        UserProvidedCacheLocator,
        UserWideCacheLocator,
    )

    probe = next(iter(sorted(root.glob("*.py"))), root / "__init__.py")
    for kind, cls in (("NUMBA_CACHE_DIR", UserProvidedCacheLocator),
                      ("in-tree", InTreeCacheLocator), ("user-wide", UserWideCacheLocator)):
        try:
            if cls.from_function(_digest, str(probe)) is not None:
                return kind
        except OSError:
            continue
    return None


def _fallback(reason: str) -> None:
    global FALLBACK_DIR
    from numba.core import config

    from .errors import QuadmanipWarning

    FALLBACK_DIR = tempfile.mkdtemp(prefix="quadmanip-numba-cache-")
    config.CACHE_DIR = FALLBACK_DIR
    os.environ["NUMBA_CACHE_DIR"] = FALLBACK_DIR  # child processes (dask workers) too
    warnings.warn(f"numba cache: {reason}; compiling into the temporary cache {FALLBACK_DIR} "
                  "for this process (later runs compile again)", QuadmanipWarning,
                  stacklevel=3)


def drop_stale_caches(package_dir: str | os.PathLike[str]) -> bool:
    """Delete this package's numba caches wherever any source changed; True if any were.

    Falls back to a temporary cache (one warning) when numba has no usable
    location; see the module docstring.
    """
    root = Path(package_dir)
    new = _digest(root)
    if new is None:
        return False
    try:
        bases = _bases(root)
    except ImportError:  # numba absent: nothing compiled, nothing to guard
        return False
    where = _locator_kind(root)
    dropped = False
    unusable: list[str] = []
    for kind, (stamp, folders) in bases.items():
        res = _refresh(stamp, folders, new, used=kind == where)
        if res is None:
            unusable.append(kind)
        dropped = dropped or bool(res)
    if where is None:
        _fallback("no writable cache folder (read-only install, NUMBA_CACHE_DIR and HOME)")
    elif where in unusable:
        _fallback(f"the {where} cache holds code compiled from older sources and is "
                  "read-only")
    return dropped
