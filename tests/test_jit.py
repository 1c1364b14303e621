"""The kernels' build mode (mpsflow.jit): serial where a process has one thread, parallel under
names of their own otherwise, so the two builds never share a cache entry."""
import json
import os
import subprocess
import sys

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
