"""The kernels' build mode (mpsflow.jit): serial where a process has one thread, parallel under
names of their own otherwise, so the two builds never share a cache entry."""
import json
import os
import subprocess
import sys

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
