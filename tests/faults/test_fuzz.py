"""Fuzz layer (issue 16, part 5): no reader ever ends in a traceback.

Every reader of :mod:`tests.faults.readers` gets random bytes and byte-level
mutations of a valid example; the scenario and parameter schemas get
hypothesis-built tables (random types in known keys).  Each input must read or
raise :class:`~quadmanip.errors.QuadmanipError`.  About 20-30 s on 2 cores.
"""

from __future__ import annotations

import math
import tempfile
import warnings
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from quadmanip.errors import QuadmanipError

from .readers import Reader, readers

READERS = readers()
FUZZ = settings(max_examples=40, deadline=None, derandomize=True, print_blob=False,
                suppress_health_check=[HealthCheck.function_scoped_fixture,
                                       HealthCheck.too_slow])


def _try(reader: Reader, data: bytes) -> None:
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / f"input{reader.suffix}"
        f.write_bytes(data)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            try:
                reader.read(f)
            except QuadmanipError as err:
                msg = str(err)
                assert msg and "\n" not in msg, f"{reader.name}: multi-line message {msg!r}"


@pytest.mark.parametrize("reader", READERS, ids=lambda r: r.name)
def test_valid_example_reads(reader):
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / f"input{reader.suffix}"
        f.write_bytes(reader.example)
        reader.read(f)


@pytest.mark.parametrize("reader", READERS, ids=lambda r: r.name)
@FUZZ
@given(data=st.binary(max_size=2048))
def test_random_bytes(reader, data):
    _try(reader, data)


@st.composite
def _mutated(draw: Any, example: bytes) -> bytes:
    b = bytearray(example)
    for _ in range(draw(st.integers(1, 8))):
        op = draw(st.sampled_from(["flip", "insert", "delete", "truncate", "dup"]))
        i = draw(st.integers(0, max(0, len(b) - 1)))
        if op == "flip" and b:
            b[i] = draw(st.integers(0, 255))
        elif op == "insert":
            b[i:i] = draw(st.sampled_from([b"\x00", b"\xef\xbb\xbf", b"nan", b"true", b"-",
                                           b"1e309", b",", b"\n", b"[", b'"', b"=", b"\xff"]))
        elif op == "delete" and b:
            del b[i:i + draw(st.integers(1, 16))]
        elif op == "truncate":
            del b[i:]
        elif op == "dup" and b:
            b[i:i] = b[i:i + draw(st.integers(1, 64))]
    return bytes(b)


@pytest.mark.parametrize("reader", READERS, ids=lambda r: r.name)
@FUZZ
@given(data=st.data())
def test_mutated_examples(reader, data):
    _try(reader, data.draw(_mutated(reader.example)))


_LEAF = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True), st.integers(-10**20, 10**20),
    st.booleans(), st.text(max_size=12), st.none(),
    st.lists(st.floats(-1e3, 1e3), max_size=10))
_VALUE = st.recursive(_LEAF, lambda c: st.one_of(st.lists(c, max_size=4),
                                                 st.dictionaries(st.text(max_size=8), c,
                                                                 max_size=4)),
                      max_leaves=12)


def _tables(base: dict[str, Any]) -> st.SearchStrategy[dict[str, Any]]:
    """``base`` with random values put at random (existing or new) dotted keys."""
    keys: list[tuple[str, ...]] = []

    def walk(d: dict[str, Any], pre: tuple[str, ...]) -> None:
        for k, v in d.items():
            keys.append(pre + (k,))
            if isinstance(v, dict):
                walk(v, pre + (k,))

    walk(base, ())

    @st.composite
    def build(draw: Any) -> dict[str, Any]:
        import copy

        d = copy.deepcopy(base)
        for _ in range(draw(st.integers(1, 4))):
            path = draw(st.sampled_from(keys))
            node = d
            for k in path[:-1]:
                node = node[k] if isinstance(node.get(k), dict) else node.setdefault(k, {})
                if not isinstance(node, dict):
                    break
            else:
                node[path[-1]] = draw(_VALUE)
        return d

    return build()


def _scenario_base() -> dict[str, Any]:
    import tomllib

    return tomllib.loads(READERS[0].example.decode())


def _params_base() -> dict[str, Any]:
    import tomllib

    return tomllib.loads(READERS[1].example.decode())


@settings(max_examples=60, deadline=None, derandomize=True)
@given(data=_tables(_scenario_base()))
def test_scenario_schema(data):
    from quadmanip.sim.scenario import _validate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            sc = _validate(data, "fuzz")
        except QuadmanipError as err:
            assert "\n" not in str(err)
            return
    assert math.isfinite(sc.duration) and not isinstance(data.get("duration"), bool)


@settings(max_examples=60, deadline=None, derandomize=True)
@given(data=_tables(_params_base()))
def test_params_schema(data):
    from quadmanip.params import params_from_dict

    try:
        p = params_from_dict(data, "fuzz")
    except QuadmanipError as err:
        assert "\n" not in str(err)
        return
    assert p.body.m > 0 and not isinstance(p.body.m, bool)
