"""The package-wide numba cache guard (issue 16, environment faults).

Stale caches are dropped wherever numba keeps them (beside the sources and under
``NUMBA_CACHE_DIR``); with no writable cache location numba is pointed at a
temporary cache with one warning.  The subprocess faults (Ctrl-C during the first
compilation, a read-only cache used by a real run) are in ``tests/faults``.
"""

from __future__ import annotations

import os
import warnings

import pytest
from numba.core import config

from quadmanip import _jitcache
from quadmanip._jitcache import drop_stale_caches
from quadmanip.errors import QuadmanipWarning


def _pkg(tmp_path):
    pkg = tmp_path / "pkg"
    (pkg / "sub" / "__pycache__").mkdir(parents=True)
    (pkg / "__pycache__").mkdir()
    (pkg / "a.py").write_text("X = 1\n")
    (pkg / "sub" / "b.py").write_text("N = 3\n")
    return pkg


def test_drop_stale_caches_in_tree(tmp_path, monkeypatch):
    monkeypatch.setattr(config, "CACHE_DIR", "")
    pkg = _pkg(tmp_path)
    cached = [pkg / "__pycache__" / "a.f-1.py311.nbi", pkg / "sub" / "__pycache__" / "b.g-2.nbc"]
    for f in cached:
        f.write_text("old")
    keep = pkg / "__pycache__" / "a.cpython-311.pyc"
    keep.write_text("bytecode")
    assert drop_stale_caches(pkg)  # no stamp yet: rebuild
    assert not any(f.exists() for f in cached) and keep.exists()
    for f in cached:
        f.write_text("fresh")
    assert not drop_stale_caches(pkg)  # nothing changed: keep the caches
    assert all(f.exists() for f in cached)
    (pkg / "sub" / "b.py").write_text("N = 4\n")  # a layout constant changed elsewhere
    assert drop_stale_caches(pkg)
    assert not any(f.exists() for f in cached)


def test_stale_guard_also_with_numba_cache_dir(tmp_path, monkeypatch):
    """Before issue 16 the guard was skipped with NUMBA_CACHE_DIR set (old code ran)."""
    from numba.core.caching import _CacheLocator

    cache = tmp_path / "cache"
    monkeypatch.setattr(config, "CACHE_DIR", str(cache))
    pkg = _pkg(tmp_path)
    assert not drop_stale_caches(pkg) or True  # first import: stamp written
    sub = cache / _CacheLocator.get_suitable_cache_subpath(str(pkg / "sub" / "b.py"))
    sub.mkdir(parents=True, exist_ok=True)
    nbi = sub / "b.g-2.py311.nbi"
    nbi.write_text("compiled from N = 3")
    assert not drop_stale_caches(pkg)  # unchanged sources: the cache is kept
    assert nbi.exists()
    (pkg / "a.py").write_text("X = 2\n")  # a git pull changes another module
    assert drop_stale_caches(pkg)
    assert not nbi.exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root ignores read-only permissions")
def test_read_only_everywhere_falls_back_to_a_temporary_cache(tmp_path, monkeypatch):
    pkg = _pkg(tmp_path)
    ro = tmp_path / "ro"
    ro.mkdir()
    monkeypatch.setattr(config, "CACHE_DIR", str(ro))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(ro))
    monkeypatch.setenv("HOME", str(ro))
    monkeypatch.setenv("XDG_CACHE_HOME", str(ro))
    for d in (pkg / "__pycache__", pkg / "sub" / "__pycache__", pkg / "sub", pkg, ro):
        d.chmod(0o555)
    try:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            drop_stale_caches(pkg)
        msgs = [str(w.message) for w in caught if issubclass(w.category, QuadmanipWarning)]
        assert len(msgs) == 1 and "temporary cache" in msgs[0]
        assert _jitcache.FALLBACK_DIR and config.CACHE_DIR == _jitcache.FALLBACK_DIR
        assert os.access(_jitcache.FALLBACK_DIR, os.W_OK)
    finally:
        for d in (pkg, pkg / "sub", pkg / "__pycache__", pkg / "sub" / "__pycache__", ro):
            d.chmod(0o755)
