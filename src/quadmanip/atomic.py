"""Atomic, safe outputs: nothing lost, nothing that looks complete and is not.

Every command that writes goes through this module (``docs/faults.md``).  The API:

:func:`check_output`
    Before any work: refuse an output that is one of the inputs (or, for a
    folder, would contain one), that cannot be created (parent a file, read-only,
    ``/proc``), or whose name is too long.  Returns the absolute target.
:func:`atomic_file`
    Context manager yielding an open temporary file beside the target; on
    success it is flushed, fsync'ed and renamed over the target (``os.replace``:
    readers see the old file or the new one, never a mix).
:func:`atomic_path`
    The same for writers that take a path (``np.savetxt``, ``savefig``, h5py).
:func:`write_text`, :func:`write_json`
    One-call forms of :func:`atomic_file`; :func:`write_json` writes strict JSON
    (:func:`strict_json`: no ``NaN``/``Infinity`` tokens; :func:`dumps_strict` for
    JSON printed on stdout).
:func:`atomic_folder`
    Context manager for a run folder: takes a lock (two writers cannot
    interleave: the second is refused), yields a staging folder beside the
    target, and on success writes :data:`COMPLETE` last and swaps the staging
    folder into place (``renameat2(RENAME_EXCHANGE)`` where the kernel has it).
    On SIGINT/SIGTERM the staging folder is kept as ``<target>.partial`` (with a
    :data:`PARTIAL` note) and the previous results stay intact; on any other
    error it is removed.
:func:`short_name`
    A file-system-safe default name from free text (a 300-character scenario
    name is shortened with a hash, not refused).
:func:`provenance`
    The record every run folder carries (``provenance.json``): package version,
    git commit, resolved scenario, parameter set, seeds, command line.
:func:`install_signal_handlers`
    SIGTERM raises :class:`~quadmanip.errors.Interrupted` (exit 143) so the
    context managers above can clean up, as SIGINT does (exit 130).

A full disk (``ENOSPC``, ``EDQUOT``, ``EFBIG`` under ``ulimit -f``) becomes a one-line
:class:`~quadmanip.errors.InputError` naming the file being written; the
previous results survive because nothing was renamed.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable, Iterator, Mapping
from pathlib import Path
from typing import IO, Any

from .errors import InputError, Interrupted, install_signal_handlers, received_signal

__all__ = [
    "COMPLETE",
    "PARTIAL",
    "PROVENANCE",
    "atomic_file",
    "atomic_folder",
    "atomic_path",
    "received_signal",
    "check_output",
    "dumps_strict",
    "install_signal_handlers",
    "is_complete",
    "provenance",
    "short_name",
    "strict_json",
    "write_json",
    "write_text",
]

#: Marker written last into a finished run folder.
COMPLETE = "COMPLETE"
#: Note written into an interrupted run's ``<target>.partial`` folder.
PARTIAL = "PARTIAL"
#: File name of the provenance record in a run folder.
PROVENANCE = "provenance.json"
_FULL = (errno.ENOSPC, errno.EFBIG, errno.EDQUOT)
_NAME_MAX = 255  # bytes of one path component (ext4, xfs, btrfs, tmpfs)
_SIGNALS = (signal.SIGINT, signal.SIGTERM)


# --------------------------------------------------------------------------- checks
def _same(a: Path, b: Path) -> bool:
    try:
        return os.path.samefile(a, b)
    except OSError:
        return a.resolve() == b.resolve()


def _writable_dir(folder: Path, what: str) -> None:
    """``folder`` exists (or can be created) and accepts new files."""
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir():
        raise InputError(f"{what} {str(folder)!r}: {str(probe)!r} is a file, not a folder")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise InputError(f"{what} {str(folder)!r}: {str(probe)!r} is not writable (read-only "
                         "folder or file system; choose another output)")
    try:  # os.access is not enough on /proc, sysfs and read-only mounts
        fd, name = tempfile.mkstemp(dir=probe, prefix=".quadmanip-probe-")
        os.close(fd)
        os.unlink(name)
    except OSError as exc:
        raise InputError(f"{what} {str(folder)!r}: cannot create files in {str(probe)!r} "
                         f"({exc.strerror or exc})") from None


def check_output(target: str | os.PathLike[str], *, inputs: Iterable[Any] = (),
                 kind: str = "file", what: str = "output") -> Path:
    """Check, before any work, that ``target`` can be written; return it absolute.

    Parameters
    ----------
    target : path
    inputs : iterable of paths
        Files the command reads: the output must not be one of them (``estimate
        -o`` given its own input destroyed it), and a folder output must not
        contain one (the folder is replaced as a whole).
    kind : {"file", "folder"}
    what : str
        Name of the option in messages (``"--out"``, ``"-o"``).

    Raises
    ------
    InputError
        Naming the target and the reason.
    """
    if kind not in ("file", "folder"):
        raise ValueError(f"kind = {kind!r}: 'file' or 'folder'")
    p = Path(os.path.abspath(os.fspath(target)))
    for part in p.parts:
        if len(os.fsencode(part)) > _NAME_MAX:
            raise InputError(f"{what} {str(target)[:60]!r}...: a path component of "
                             f"{len(os.fsencode(part))} bytes (at most {_NAME_MAX})")
    for raw in inputs:
        if raw is None:
            continue
        src = Path(os.path.abspath(os.fspath(raw)))
        if src == p or (src.exists() and p.exists() and _same(src, p)):
            raise InputError(f"{what} {str(target)!r} is also an input: writing it would "
                             "destroy the input; choose another output")
        if kind == "folder" and (p in src.parents):
            raise InputError(f"{what} {str(target)!r} contains the input {str(raw)!r}: the "
                             "folder is replaced as a whole; choose another output folder")
    if kind == "file":
        if p.is_dir():
            raise InputError(f"{what} {str(target)!r} is a folder; give a file name")
    else:
        if p.exists() and not p.is_dir():
            raise InputError(f"{what} {str(target)!r} is a file; give a folder")
        if p.is_dir() and any(p.iterdir()) and not _is_run_folder(p):
            raise InputError(f"{what} {str(target)!r} exists and is not a quadmanip run "
                             f"folder (no {COMPLETE} or summary.json): it would be replaced as "
                             "a whole; choose a new or empty folder")
        if (p.parent / f".{p.name[:200]}.lock").exists():  # refuse now, not after the run
            _Lock(p, what).release()
    _writable_dir(p.parent, what)
    return p


def _is_run_folder(p: Path) -> bool:
    return (p / COMPLETE).is_file() or (p / "summary.json").is_file() or \
        (p / "comparison.md").is_file()


def is_complete(folder: str | os.PathLike[str]) -> bool:
    """True when ``folder`` is a finished run folder (its :data:`COMPLETE` marker exists)."""
    return (Path(folder) / COMPLETE).is_file()


def short_name(text: str, limit: int = 80) -> str:
    """A lower-case ``[a-z0-9-]`` name from ``text``, at most ``limit`` characters.

    Longer names are cut and given an 8-character hash of the full text, so two
    long names that share a prefix still differ.
    """
    slug = re.sub(r"[^A-Za-z0-9]+", "-", text).strip("-").lower() or "run"
    if len(slug) <= limit:
        return slug
    digest = hashlib.sha256(text.encode()).hexdigest()[:8]
    return slug[:limit - 9].rstrip("-") + "-" + digest


# --------------------------------------------------------------------------- signals
@contextlib.contextmanager
def _signals_blocked() -> Iterator[None]:
    """Hold SIGINT/SIGTERM during the few system calls that publish a result."""
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _SIGNALS)
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


def _umask_mode(mode: int) -> int:
    """``mode`` less the process umask (mkstemp/mkdtemp create 0600/0700)."""
    mask = os.umask(0)
    os.umask(mask)
    return mode & ~mask


def _full_disk(exc: OSError, file: Path | str, target: Path) -> InputError:
    return InputError(f"cannot write {str(file)!r}: {exc.strerror or exc} (disk full or file "
                      f"size limit); nothing was replaced at {str(target)!r}")


# --------------------------------------------------------------------------- files
def _fsync_dir(folder: Path) -> None:
    with contextlib.suppress(OSError):
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


@contextlib.contextmanager
def atomic_file(target: str | os.PathLike[str], mode: str = "w", *, encoding: str = "utf-8",
                inputs: Iterable[Any] = (), what: str = "output") -> Iterator[IO[Any]]:
    """Open a temporary file beside ``target``; rename it over ``target`` on success.

    >>> with atomic_file("out.csv") as fh:          # doctest: +SKIP
    ...     fh.write("t,x\\n0,1\\n")

    On an exception (or SIGINT/SIGTERM) the temporary file is removed and the
    previous ``target`` is left as it was.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode = {mode!r}: 'w' or 'wb'")
    p = check_output(target, inputs=inputs, kind="file", what=what)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name[:200]}.", suffix=".tmp")
    try:
        os.fchmod(fd, _umask_mode(0o666))
        with os.fdopen(fd, mode, **({} if "b" in mode else {"encoding": encoding,
                                                              "newline": ""})) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        with _signals_blocked():
            os.replace(tmp, p)
        _fsync_dir(p.parent)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if exc.errno in _FULL:
            raise _full_disk(exc, p, p) from None
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise


@contextlib.contextmanager
def atomic_path(target: str | os.PathLike[str], *, inputs: Iterable[Any] = (),
                what: str = "output") -> Iterator[Path]:
    """A temporary path beside ``target`` (same suffix) for writers that take a path
    (``np.savetxt``, ``savefig``, ``h5py``); renamed over ``target`` on success.

    >>> with atomic_path("fits.png") as tmp:        # doctest: +SKIP
    ...     fig.savefig(tmp)
    """
    p = check_output(target, inputs=inputs, kind="file", what=what)
    p.parent.mkdir(parents=True, exist_ok=True)
    fd, name = tempfile.mkstemp(dir=p.parent, prefix=f".{p.stem[:200]}.tmp-", suffix=p.suffix)
    os.fchmod(fd, _umask_mode(0o666))
    os.close(fd)
    tmp = Path(name)
    try:
        yield tmp
        with contextlib.suppress(OSError):
            fd = os.open(tmp, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)
        with _signals_blocked():
            os.replace(tmp, p)
        _fsync_dir(p.parent)
    except OSError as exc:
        with contextlib.suppress(OSError):
            tmp.unlink()
        if exc.errno in _FULL:
            raise _full_disk(exc, p, p) from None
        raise
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise


def write_text(target: str | os.PathLike[str], text: str, *, inputs: Iterable[Any] = (),
               what: str = "output") -> Path:
    """Write ``text`` to ``target`` atomically; returns the target."""
    with atomic_file(target, "w", inputs=inputs, what=what) as fh:
        fh.write(text)
    return Path(target)


def strict_json(obj: Any) -> Any:
    """``obj`` made JSON-safe: numpy scalars and arrays to Python, every non-finite
    float to ``None``, and a top-level ``"nulls"`` map ``{path: "NaN" | "Infinity" |
    "-Infinity"}`` saying why a value is null (RFC 8259 has no NaN token)."""
    nulls: dict[str, str] = {}

    def walk(x: Any, path: str) -> Any:
        if isinstance(x, Mapping):
            return {str(k): walk(v, f"{path}.{k}" if path else str(k)) for k, v in x.items()}
        if isinstance(x, list | tuple):
            return [walk(v, f"{path}[{i}]") for i, v in enumerate(x)]
        if hasattr(x, "tolist") and not isinstance(x, str | bytes):  # numpy array/scalar
            return walk(x.tolist(), path)
        if isinstance(x, bool) or x is None or isinstance(x, str | int):
            return x
        if isinstance(x, float):
            if math.isfinite(x):
                return x
            nulls[path] = "NaN" if math.isnan(x) else ("Infinity" if x > 0 else "-Infinity")
            return None
        if isinstance(x, os.PathLike):
            return os.fspath(x)
        raise TypeError(f"{path}: {type(x).__name__} is not JSON data")

    out = walk(obj, "")
    if nulls:
        if not isinstance(out, dict):
            out = {"value": out}
        out["nulls"] = nulls
    return out


def dumps_strict(obj: Any, **kw: Any) -> str:
    """``json.dumps`` of :func:`strict_json` ``(obj)``: never a NaN or Infinity token."""
    return json.dumps(strict_json(obj), allow_nan=False, **kw)


def write_json(target: str | os.PathLike[str], obj: Any, *, inputs: Iterable[Any] = (),
               what: str = "output") -> Path:
    """Write ``obj`` as strict JSON (:func:`strict_json`) to ``target`` atomically."""
    text = dumps_strict(obj, indent=2) + "\n"
    return write_text(target, text, inputs=inputs, what=what)


# --------------------------------------------------------------------------- folders
class _Lock:
    """An exclusive, non-blocking ``flock`` on ``.<name>.lock`` beside the target."""

    def __init__(self, target: Path, what: str) -> None:
        import fcntl

        self.path = target.parent / f".{target.name[:200]}.lock"
        for _ in range(10):
            fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                holder = ""
                with contextlib.suppress(OSError, ValueError):
                    holder = f" by pid {int(self.path.read_text().strip())}"
                raise InputError(f"{what} {str(target)!r} is being written{holder} (lock "
                                 f"{self.path.name}); wait for that run or choose another "
                                 "output") from None
            # the file may have been removed and re-created by a finishing writer
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except OSError:
                same = False
            if same:
                self.fd = fd
                os.ftruncate(fd, 0)
                os.write(fd, f"{os.getpid()}\n".encode())
                return
            os.close(fd)
        raise InputError(f"{what} {str(target)!r}: could not take the lock {self.path}")

    def release(self) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.path)
        os.close(self.fd)


_RENAME_EXCHANGE = 2
_AT_FDCWD = -100


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths atomically (Linux ``renameat2``); False where not available."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return False
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                   ctypes.c_uint]
    rc = fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if rc == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _publish(staging: Path, target: Path) -> None:
    """Put ``staging`` at ``target``; the previous ``target`` (if any) is removed after."""
    if not target.exists():
        os.rename(staging, target)
        return
    if _exchange(staging, target):
        shutil.rmtree(staging, ignore_errors=True)  # now the old results
        return
    old = target.parent / f".{target.name[:200]}.old-{os.getpid()}"
    os.rename(target, old)
    os.rename(staging, target)
    shutil.rmtree(old, ignore_errors=True)


def _newest(folder: Path) -> Path | None:
    files = [f for f in folder.rglob("*") if f.is_file()]
    return max(files, key=lambda f: f.stat().st_mtime_ns) if files else None


def _fsync_tree(folder: Path) -> None:
    for f in folder.rglob("*"):
        if f.is_file():
            with contextlib.suppress(OSError):
                fd = os.open(f, os.O_RDONLY)
                try:
                    os.fsync(fd)
                finally:
                    os.close(fd)
    _fsync_dir(folder)


@contextlib.contextmanager
def atomic_folder(target: str | os.PathLike[str], *, inputs: Iterable[Any] = (),
                  what: str = "output folder", keep_partial: bool = True,
                  record: Mapping[str, Any] | None = None) -> Iterator[Path]:
    """Build a run folder in a staging folder and swap it into place when complete.

    >>> with atomic_folder("runs/x", record=provenance(scenario=sc)) as d:   # doctest: +SKIP
    ...     (d / "timeseries.csv").write_text(...)
    ...     write_json(d / "summary.json", summary)

    Parameters
    ----------
    target : path
        The run folder.  An existing run folder is replaced as a whole; an
        existing folder that is not a run folder is refused (:func:`check_output`).
    inputs : iterable of paths
        Files the run reads (refused as outputs, or inside the folder).
    keep_partial : bool
        On SIGINT/SIGTERM keep what was written as ``<target>.partial`` (with a
        :data:`PARTIAL` note); otherwise remove it.
    record : mapping, optional
        Written as :data:`PROVENANCE` (strict JSON) before :data:`COMPLETE`.

    Raises
    ------
    InputError
        Another process holds the folder's lock, the folder cannot be written, or
        the disk filled up (naming the file being written; nothing is replaced).
    """
    p = check_output(target, inputs=inputs, kind="folder", what=what)
    p.parent.mkdir(parents=True, exist_ok=True)
    lock = _Lock(p, what)
    staging: Path | None = None
    try:
        staging = Path(tempfile.mkdtemp(dir=p.parent, prefix=f".{p.name[:200]}.tmp-"))
        staging.chmod(_umask_mode(0o777))
        try:
            yield staging
            if record is not None:
                write_json(staging / PROVENANCE, record)
            (staging / COMPLETE).write_text(
                f"completed {time.strftime('%Y-%m-%dT%H:%M:%SZ', time.gmtime())}\n")
            _fsync_tree(staging)
            with _signals_blocked():
                _publish(staging, p)
            staging = None
            _fsync_dir(p.parent)
        except OSError as exc:
            if exc.errno in _FULL:
                where = exc.filename or (staging and _newest(staging)) or p
                raise _full_disk(exc, where, p) from None
            raise
        except (KeyboardInterrupt, Interrupted) as exc:
            if staging is not None and keep_partial and any(staging.iterdir()):
                with _signals_blocked():
                    part = p.parent / f"{p.name}.partial"
                    shutil.rmtree(part, ignore_errors=True)
                    with contextlib.suppress(OSError):
                        why = getattr(exc, "signum", signal.SIGINT)
                        (staging / PARTIAL).write_text(
                            f"interrupted by {signal.Signals(why).name}: incomplete results "
                            f"of {p.name}\n")
                    with contextlib.suppress(OSError):
                        os.rename(staging, part)
                        staging = None
            raise
    finally:
        if staging is not None:
            shutil.rmtree(staging, ignore_errors=True)
        lock.release()


# --------------------------------------------------------------------------- provenance
def _git(*args: str) -> str | None:
    here = Path(__file__).resolve().parent
    try:
        out = subprocess.run(["git", "-C", str(here), *args], capture_output=True, text=True,
                             timeout=5, check=False)
    except (OSError, subprocess.SubprocessError):
        return None
    return out.stdout.strip() if out.returncode == 0 else None


def provenance(*, scenario: Any = None, params: Any = None,
               seeds: Mapping[str, int] | None = None, **extra: Any) -> dict[str, Any]:
    """What a reviewer, ``--resume`` or a tuning record needs to reproduce a result.

    Parameters
    ----------
    scenario, params : pydantic models, optional
        Recorded resolved (``model_dump(mode="json")``: every default filled in).
    seeds : mapping, optional
        Every seed the run used, by name.
    **extra
        More JSON data (the command's options).
    """
    from . import __version__

    commit = _git("rev-parse", "HEAD")
    dirty = None
    if commit is not None:
        status = _git("status", "--porcelain", "--untracked-files=no")
        dirty = bool(status) if status is not None else None
    import numpy as np

    rec: dict[str, Any] = {
        "package": "quadmanip", "version": __version__, "git_commit": commit,
        "git_dirty": dirty, "python": sys.version.split()[0], "numpy": np.__version__,
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime()),
        "argv": list(sys.argv),
    }
    if scenario is not None:
        rec["scenario"] = scenario.model_dump(mode="json")
    if params is not None:
        rec["params"] = params.model_dump(mode="json")
    rec["seeds"] = dict(seeds or {})
    rec.update(extra)
    return rec
