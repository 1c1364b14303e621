"""The kernels' build mode (mpsflow.jit): serial where a process has one thread, parallel under
names of their own otherwise, so the two builds never share a cache entry."""
import json
import os
import subprocess
import sys

import numba
import numpy as np
import pytest
from numba import njit
from numba.core.errors import TypingError

from mpsflow import jit

_REPORT = """
import json
from mpsflow import jit
print(json.dumps({"parallel": jit.PARALLEL, "kernels": {
    k.py_func.__module__ + "." + k.py_func.__qualname__:
        [bool(k.targetoptions.get("parallel", False)), k._cache._cache_file._index_path]
    for k in jit.package_kernels()}}))
"""


def _report(threads):
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    res = subprocess.run([sys.executable, "-c", _REPORT], env=env, capture_output=True,
                         text=True, timeout=300, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_one_thread_builds_serial_kernels_under_their_plain_names():
    one = _report(1)
    assert one["parallel"] is False
    kernels = one["kernels"]
    assert len(kernels) > 40
    assert not any(par for par, _ in kernels.values())
    assert not any(name.endswith("_parallel") for name in kernels)
    assert "mpsflow.operators.pair_geometry" in kernels


def test_parallel_build_has_cache_entries_of_its_own():
    """This process (NUMBA_NUM_THREADS from the machine, or as CI sets it) against a process
    with one thread: where both builds exist, no cache index file is shared."""
    one = _report(1)
    if not jit.PARALLEL:  # a one-core machine: this process is the serial build too
        return
    here = {k.py_func.__qualname__: k for k in jit.package_kernels()}
    assert all(name.endswith("_parallel") for name in here)
    assert here["pair_geometry_parallel"].targetoptions.get("parallel") is True
    serial_paths = {path for _, path in one["kernels"].values()}
    assert not serial_paths & {k._cache._cache_file._index_path for k in here.values()}


@njit
def _pair_sums_vector(cols, vals, arr):
    su = 0.0
    sv = 0.0
    for k in range(cols.shape[0]):
        su, sv = jit.madd_pair(su, sv, vals[k], arr, np.uint64(cols[k]))
    return su, sv


@njit
def _pair_sums_scalar(cols, vals, arr):
    su = 0.0
    sv = 0.0
    for k in range(cols.shape[0]):
        c = np.uint64(cols[k])
        su += vals[k] * arr[c]
        sv += vals[k] * arr[c + np.uint64(1)]
    return su, sv


def test_madd_pair_is_the_scalar_multiply_and_add_to_the_last_bit():
    """Random magnitudes over 600 decades, signed zeros and subnormals: the two-lane form
    rounds each lane exactly as the scalar form does (no fused multiply-add, no reordering)."""
    rng = np.random.default_rng(7)
    arr = rng.standard_normal(400) * 10.0 ** rng.integers(-300, 300, 400)
    arr[:8] = [0.0, -0.0, 5e-324, -5e-324, 1e-310, np.inf, -1e308, 1e308]
    for _ in range(20):
        n = int(rng.integers(1, 40))
        cols = 2 * rng.integers(0, 199, n).astype(np.int32)
        vals = rng.standard_normal(n) * 10.0 ** rng.integers(-20, 20, n)
        vec = _pair_sums_vector(cols, vals, arr)
        ref = _pair_sums_scalar(cols, vals, arr)
        assert np.array_equal(np.array(vec), np.array(ref), equal_nan=True)
        assert [np.signbit(a) for a in vec] == [np.signbit(a) for a in ref]


def test_madd_pair_refuses_a_signed_index():
    @njit
    def signed(arr):
        return jit.madd_pair(0.0, 0.0, 1.0, arr, 0)

    with pytest.raises(TypingError):
        signed(np.zeros(2))


_M = 3


@njit
def _moments_stack(x, w):  # sums of w x^a, a = 0.._M - 1, accumulated on the stack
    acc = numba.carray(jit.stack_buffer(_M), (_M,))
    for a in range(_M):
        acc[a] = 0.0
    for i in range(x.shape[0]):
        t = w[i]
        for a in range(_M):
            acc[a] += t
            t *= x[i]
    return acc.copy()


@njit
def _moments_heap(x, w):
    acc = np.zeros(_M)
    for i in range(x.shape[0]):
        t = w[i]
        for a in range(_M):
            acc[a] += t
            t *= x[i]
    return acc


def test_stack_buffer_accumulates_to_the_heap_arrays_bits():
    rng = np.random.default_rng(8)
    x, w = rng.standard_normal(1001), rng.standard_normal(1001)
    stack, heap = _moments_stack(x, w), _moments_heap(x, w)
    assert np.array_equal(stack, heap)
    np.testing.assert_allclose(heap, [w.sum(), (w * x).sum(), (w * x * x).sum()], rtol=1e-12)


def test_stack_buffer_refuses_a_size_known_only_at_run_time():
    @njit
    def sized_at_run_time(n):
        return numba.carray(jit.stack_buffer(n), (1,))[0]

    with pytest.raises(TypingError):
        sized_at_run_time(np.int64(3))


def _package_imports(source):
    """The package modules a module imports at its top level (``from .x import``, ``from .
    import x``, also inside a top-level if / try): the globals its compiled code can see; an
    import inside a Python function is not one of them."""
    import ast

    found, todo = set(), list(ast.parse(source).body)
    while todo:
        node = todo.pop()
        if isinstance(node, (ast.If, ast.Try)):
            todo += node.body + node.orelse + getattr(node, "finalbody", []) + [
                s for h in getattr(node, "handlers", []) for s in h.body]
        elif isinstance(node, ast.ImportFrom) and node.level == 1:
            if node.module:
                found.add(node.module.split(".")[0])
            else:
                found.update(a.name for a in node.names)
    return found


def test_numeric_modules_are_the_kernel_modules_and_what_they_import():
    """jit.NUMERIC_MODULES (the sources of jit.FINGERPRINT) is every module that defines a
    kernel, plus every package module those import at their top level: the code and constants
    compiled kernels can reach."""
    from pathlib import Path

    import mpsflow

    root = Path(mpsflow.__file__).parent
    sources = {p.stem: p.read_text() for p in root.glob("*.py")}
    with_kernels = {m for m, text in sources.items()
                    if "@kernel(" in text or "cached_kernel(" in text or m == "jit"}
    assert {"ppe", "viscosity", "sparse", "stepper", "operators", "linsolve"} <= with_kernels
    reach = set(with_kernels)
    for m in with_kernels:
        reach |= _package_imports(sources[m]) - {"__init__"}
    assert set(jit.NUMERIC_MODULES) == reach
    assert jit.FINGERPRINT == jit.numerics_fingerprint(root)


def test_fingerprint_follows_the_numeric_modules_only(tmp_path):
    """numerics_fingerprint changes with any byte of a numeric module, not with another file."""
    for name in ("a", "b", "other"):
        (tmp_path / f"{name}.py").write_text(f"X = '{name}'\n")
    base = jit.numerics_fingerprint(tmp_path, ("a", "b"))
    (tmp_path / "other.py").write_text("X = 'changed'\n")
    assert jit.numerics_fingerprint(tmp_path, ("a", "b")) == base
    (tmp_path / "b.py").write_text("X = 'b' \n")
    assert jit.numerics_fingerprint(tmp_path, ("a", "b")) != base


def test_every_kernel_cache_entry_carries_the_fingerprint():
    """The stamp each kernel's cache index is checked against holds jit.FINGERPRINT (a numba
    whose cache internals moved would fail here, not silently run stale code)."""
    kernels = jit.package_kernels()
    assert len(kernels) > 50
    for k in kernels:
        stamp = k._cache._cache_file._source_stamp
        assert isinstance(stamp, tuple) and stamp[-1] == jit.FINGERPRINT, k.py_func.__qualname__


_PAIRS = """
import numpy as np
from mpsflow.operators import active_pairs
l0, n = 1e-3, 8
gx, gy = np.meshgrid((np.arange(n) + 0.5) * l0, np.arange(n) * l0)
x, y = gx.ravel().copy(), gy.ravel().copy()
kind = np.zeros(x.size, dtype=np.int8)
m = x.size  # every other particle a candidate neighbour (no neighbours.py code involved)
nbr = np.array([j for i in range(m) for j in range(m) if j != i], dtype=np.int32)
start = np.arange(m + 1, dtype=np.int64) * (m - 1)
ps, pe = active_pairs(x, y, kind, start, nbr, 2.1 * l0, n * l0)[:2]
print(int((pe - ps[:-1]).sum()))
"""


def test_an_edit_of_a_callee_module_recompiles_its_cached_callers(tmp_path):
    """operators.active_pairs (cached) calls neighbours.periodic_dx.  A copy of the package
    computes the pairs of a periodic lattice, filling a cache; then periodic_dx is edited to
    wrap nothing, and the next process must run the edited code (fewer pairs), not the cached
    caller's old copy of it, which numba's own per-file check would have loaded."""
    import shutil

    import mpsflow

    src = tmp_path / "src"
    shutil.copytree(os.path.dirname(mpsflow.__file__), src / "mpsflow",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nb[ic]"))
    env = dict(os.environ, PYTHONPATH=str(src), NUMBA_CACHE_DIR=str(tmp_path / "cache"),
               NUMBA_NUM_THREADS="1")

    def pairs():
        res = subprocess.run([sys.executable, "-c", _PAIRS], env=env, capture_output=True,
                             text=True, timeout=600, cwd=tmp_path)
        assert res.returncode == 0, res.stderr
        return int(res.stdout.split()[-1])

    wrapped = pairs()
    assert pairs() == wrapped  # loaded from the cache: the same
    f = src / "mpsflow" / "neighbours.py"
    text = f.read_text()
    edited = text.replace("        return dx - Lx\n", "        return dx\n").replace(
        "        return dx + Lx\n", "        return dx\n")
    assert edited != text
    f.write_text(edited)
    unwrapped = pairs()
    assert unwrapped < wrapped


def test_every_cached_kernel_has_a_cache_index_of_its_own():
    """numba names a kernel's cache index by qualname and line; two kernels sharing one (as
    kernels made by one factory would) can be mis-numbered by two processes compiling on a
    cold cache at once, and then load each other's machine code."""
    from mpsflow import viscosity
    from mpsflow.jit import package_kernels

    kernels = {id(k): k for k in package_kernels()}
    assert len(kernels) > 20 and viscosity._sub16 in kernels.values()
    index = {}
    for k in kernels.values():
        index.setdefault(k._cache._cache_file._index_path, []).append(k.py_func)
    shared = {path: funcs for path, funcs in index.items() if len(funcs) > 1}
    assert not shared


def test_kernel_refuses_fastmath():
    with pytest.raises(TypeError, match="fastmath"):
        jit.kernel(fastmath=True)


_ASM = """
import json
import numpy as np
from numba import njit, types as t
from mpsflow import linsolve, sparse

m2i, m2f = t.Array(t.int32, 2, "C"), t.Array(t.float64, 2, "C")
f1 = t.Array(t.float64, 1, "C")


@njit(fastmath=True)
def reassociated(cols, vals, x, b, out):  # the residual as fastmath compiles it
    n, width = cols.shape
    for i in range(n):
        s = 0.0
        for k in range(width):
            s += vals[i, k] * x[np.uint64(cols[i, k])]
        out[i] = b[i] - s


def gathers(fn, sig):
    fn.compile(sig)
    lines = fn.inspect_asm(sig).splitlines()
    return sum("gather" in ln.split()[0] for ln in lines if ln.startswith("\\t") and ln.split())


print(json.dumps({
    "control": gathers(reassociated, (m2i, m2f, f1, f1, f1)),
    "residual": gathers(sparse.ell_residual, (m2i, m2f, f1, f1, f1)),
    "smoother": gathers(linsolve._gs, (m2i, m2f, f1, f1, f1, t.boolean)),
    "product": gathers(sparse.ell_product_exact, (m2i, m2f, f1, f1)),
    "product and add": gathers(sparse.ell_product_add, (m2i, m2f, f1, f1)),
    "product and dot": gathers(sparse.ell_product_dot, (m2i, m2f, f1, f1)),
}))
"""


@pytest.mark.parametrize("cpu", ["icelake-server", "znver4"])
def test_v_cycle_kernels_have_no_gathers_on_an_avx512_target(cpu, tmp_path):
    """The V-cycle's smoother, residual and transfers and the CG product, compiled (not run)
    for an AVX-512 processor: scalar row sums, no gather instruction; the same residual compiled
    with fastmath does gather there (the control: the target does have them)."""
    env = dict(os.environ, NUMBA_CPU_NAME=cpu, NUMBA_CPU_FEATURES="",
               NUMBA_CACHE_DIR=str(tmp_path), NUMBA_NUM_THREADS="1")
    res = subprocess.run([sys.executable, "-c", _ASM], env=env, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr
    counts = json.loads(res.stdout.strip().splitlines()[-1])
    assert counts.pop("control") > 0
    assert counts == dict.fromkeys(counts, 0)
