"""The compiled loop runs without numba's reference counting (``sim/_loop.py``).

With numba's runtime (NRT) on, every array an njit function receives or slices is
reference-counted with an atomic increment and decrement: 122 of them per control
sample with fbl before the loop and its kernels were compiled with ``_nrt=False``
(~22 % of the loop's time in perf).  These tests keep it that way:

* the loop's compiled code (the library numba links for ``run_chunk``: the loop and
  every kernel it calls) holds no ``NRT_incref``/``NRT_decref`` call outside the
  kernels that allocate (``_nrt=True``), on the true state and on the DCM estimate;
* every njit function in the package that allocates an array says ``_nrt=True``
  (numba compiles a kernel with the runtime flag of its first caller when it does
  not say, so an allocating kernel reached first from the loop would fail to compile,
  and numba reports that as a ``ForceLiteralArg`` that does not name it).
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

import quadmanip

PKG = Path(quadmanip.__file__).resolve().parent

#: numpy calls that allocate an array (the AST scan's list; array expressions such as
#: ``a + b`` on arrays also allocate and are not seen: numba then refuses to compile).
ALLOCATING = {"empty", "zeros", "ones", "full", "array", "copy", "ascontiguousarray",
              "empty_like", "zeros_like", "ones_like", "full_like", "concatenate",
              "arange", "linspace", "dot", "sort", "argsort", "cumsum", "stack", "where"}


def _njit_functions():
    for path in sorted(PKG.rglob("*.py")):
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if not isinstance(fn, ast.FunctionDef):
                continue
            decs = [ast.unparse(d) for d in fn.decorator_list if "njit" in ast.unparse(d)]
            if decs:
                yield path, fn, decs[0]


def _allocates(fn: ast.FunctionDef) -> bool:
    for node in ast.walk(fn):
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute):
            f = node.func
            if f.attr == "copy" or (isinstance(f.value, ast.Name) and f.value.id == "np"
                                    and f.attr in ALLOCATING):
                return True
    return False


def _nrt_true_names() -> set[str]:
    return {fn.name for _, fn, dec in _njit_functions() if "_nrt=True" in dec}


def test_every_allocating_kernel_says_nrt_true():
    bad = [f"{p.relative_to(PKG)}:{fn.lineno} {fn.name}" for p, fn, dec in _njit_functions()
           if _allocates(fn) and "_nrt=True" not in dec]
    assert not bad, f"njit functions that allocate without _nrt=True: {bad}"


def test_the_scan_sees_allocation():
    # the scan above must be able to fail: a kernel with np.empty is seen
    fn = ast.parse("def f(n):\n    a = np.empty(n)\n    return a\n").body[0]
    assert _allocates(fn)
    fn = ast.parse("def f(a):\n    a[0] = 1.0\n").body[0]
    assert not _allocates(fn)


_CHILD = r"""
import json, re, sys
from numba import njit, typeof, types
from quadmanip.sim import Engine, _loop, load_scenario
e = Engine(load_scenario(sys.argv[1]).with_controller(sys.argv[2]))
e.advance(1)
sig = (tuple(types.literal(v) for v in e._kinds) + (typeof(0), typeof(0))
       + tuple(typeof(a) for a in e.bundles()))
# the same loop body with the runtime on, over the same kernels: the check must see it
nrt_loop = njit(error_model="numpy", _nrt=True)(_loop.run_chunk.py_func)
nrt_loop.compile(sig)


def refcounted(ir):
    found = {}
    for body in re.split(r"\n(?=define )", ir):
        if not body.startswith("define"):
            continue
        name = re.match(r'define .*?@"?([^"(]+)', body).group(1)
        if name.startswith(("NRT_", "_ZN7cpython", "cfunc")):
            continue  # the runtime itself; the Python entry's wrapper (boxing)
        n = body.count("@NRT_incref(") + body.count("@NRT_decref(")
        if n:
            found[name] = n
    return {"functions": ir.count("\ndefine "), "found": found}


print(json.dumps({"loop": refcounted(_loop.run_chunk.overloads[sig].library.get_llvm_str()),
                  "nrt_loop": refcounted(nrt_loop.overloads[sig].library.get_llvm_str())}))
"""


@pytest.fixture(scope="module")
def loop_ir(tmp_path_factory):
    """The loop's functions with reference counting, by their mangled names: compiled
    in a fresh process with an empty numba cache (numba gives no IR for cached code)."""
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path_factory.mktemp("numba_cache")))
    out = subprocess.run([sys.executable, "-c", _CHILD, "thesis", "fbl"], env=env,
                         capture_output=True, text=True, timeout=600, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_loop_has_no_reference_counting(loop_ir):
    assert loop_ir["loop"]["functions"] >= 5, loop_ir  # loop, controller, dynamics, ...
    allowed = _nrt_true_names()
    # a mangled name holds the Python name as a length-prefixed part: "9run_chunkB3v38"
    bad = {name: n for name, n in loop_ir["loop"]["found"].items()
           if not any(f"{len(a)}{a}B" in name for a in allowed)}
    assert not bad, f"reference counting in the compiled loop: {bad}"


def test_the_ir_check_sees_reference_counting(loop_ir):
    # the check above must be able to fail: the same body with the runtime on counts
    assert any("run_chunk" in name for name in loop_ir["nrt_loop"]["found"]), loop_ir
