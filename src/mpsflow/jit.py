"""How the package's numba kernels are compiled: one decorator, ``kernel``, for all of them.

Every kernel is cached on disk (``cache=True``).  Those written with ``prange`` are compiled
parallel only where they can run so: when this process may use more than one numba thread
(``NUMBA_NUM_THREADS`` > 1, read when the package is imported).  With one thread (the pipeline
sets ``NUMBA_NUM_THREADS={threads}``, 1 by default) a parallel kernel can only ever run serial,
and compiling it serial costs about a quarter less time on a cold cache (no parfor passes, no
thread-pool launch per loop) for the same results to the last bit (the loops have no
reductions, so the order of every sum is the same:
``tests/test_reliability.py::test_two_processes_with_1_and_2_threads_are_bitwise_identical``).

numba keys a cached kernel by its qualified name and source line, not by its flags, so in the
parallel mode every kernel takes the suffix ``_parallel``: the two modes keep separate cache
entries in one cache directory (a caller's entry holds the code of its callees, so the
callers are renamed too).
"""
from __future__ import annotations

import numba
from numba import njit

#: Whether ``prange`` loops are compiled parallel in this process (see the module docstring).
PARALLEL = numba.config.NUMBA_NUM_THREADS > 1


def kernel(*, parallel: bool = False, name: str | None = None, **flags):
    """``njit(cache=True, **flags)``, parallel if ``parallel`` and the process has threads.

    ``name``: the kernel's name (a factory-made function needs one of its own, so a cache index
    of its own: ``pressure.cached_kernel``)."""

    def decorate(py_func):
        if name is not None:
            py_func.__name__ = py_func.__qualname__ = name
        if PARALLEL:
            py_func.__qualname__ += "_parallel"
        return njit(cache=True, parallel=parallel and PARALLEL, **flags)(py_func)

    return decorate


def package_kernels():
    """Every cached kernel of the package (importing each module), once each: the tests check
    their cache names with it."""
    import importlib
    import pkgutil

    from numba.core.registry import CPUDispatcher

    import mpsflow

    found = {}
    for info in pkgutil.iter_modules(mpsflow.__path__):
        if info.name == "__main__":
            continue
        module = importlib.import_module(f"mpsflow.{info.name}")
        for obj in vars(module).values():
            if isinstance(obj, CPUDispatcher) and obj._cache._cache_file is not None:
                found[id(obj)] = obj
    return list(found.values())
