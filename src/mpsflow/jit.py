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

numba checks a cached kernel against its own source file only, while a compiled caller holds
the code of its callees from other modules too: after an edit of ``neighbours.py``, say, the
cached ``operators.active_pairs`` would go on running the old ``periodic_dx``.  So every
kernel's cache entry here is stamped with ``FINGERPRINT`` as well, a hash of all the modules
compiled code can reach (``NUMERIC_MODULES``), and an edit of any of them recompiles every
kernel once (about 40 s for a 0.2 mm run) instead of leaving stale code in the cache.  Edits of
the other modules (analysis, plots, CLI) keep the cache.

No kernel is compiled with ``fastmath`` (``kernel`` refuses it).  It lets LLVM reassociate a
row sum over gathered neighbours, ``s += a[k] * x[col[k]]``, and vectorise it, and what that
gives depends on the processor that compiles it: on one with AVX-512 the vectoriser emits gather
instructions (``vgatherdpd``, masked, 256- or 512-bit by the CPU's preferred width); on one
without it, scalar loads packed into vectors.  Gathers cost several times more on Intel cores
that carry the Gather Data Sampling microcode (Skylake to Ice Lake and Tiger Lake): the
multigrid V-cycle ran 4x slower per particle on an Ice Lake Xeon than on a Zen 2, the rest of
the step as fast.  The summation order, so the last bits, also followed the vector width.  The
row sums in stored order are scalar code on every x86 target, no slower where gathers are cheap
(``benchmarks/README.md``), and give the same bits on every host
(``tests/test_jit.py::test_v_cycle_kernels_have_no_gathers_on_an_avx512_target``).

``madd_pair`` is an intrinsic for the kernels' hot loops: a two-lane multiply and add on an
interleaved (u, v) pair, the scalar operations to the last bit.  ``stack_buffer`` gives a kernel
a few accumulators on the stack, which the compiler keeps in registers.
"""
from __future__ import annotations

import hashlib
from pathlib import Path

import numba
from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic


#: Whether ``prange`` loops are compiled parallel in this process (see the module docstring).
PARALLEL = numba.config.NUMBA_NUM_THREADS > 1


#: The modules whose code or global constants compiled kernels can reach: those that define
#: kernels and the package modules they import at top level (``tests/test_jit.py`` derives the
#: set from the sources and checks it against this one).
NUMERIC_MODULES = ("boundaries", "compile_lock", "jit", "kernels", "linsolve", "moving_wall",
                   "neighbours", "operators", "ppe", "projection", "reference_operators", "scheme", "solver",
                   "sparse", "stepper", "viscosity")


def numerics_fingerprint(root: str | Path | None = None,
                         modules: tuple[str, ...] = NUMERIC_MODULES) -> str:
    """sha256 of the sources of ``modules`` (files ``root/<name>.py``, by default this
    package's), in the order given."""
    root = Path(__file__).resolve().parent if root is None else Path(root)
    h = hashlib.sha256()
    for name in modules:
        h.update(name.encode() + b"\0" + (root / f"{name}.py").read_bytes() + b"\0")
    return h.hexdigest()


#: This installation's ``numerics_fingerprint``, part of every kernel's cache stamp.
FINGERPRINT = numerics_fingerprint()


def _stamp(dispatcher):
    """Make the dispatcher's on-disk cache stale whenever ``FINGERPRINT`` changes: numba keeps
    its source stamp (the kernel's own file) in the index and treats an index with another
    stamp as empty, so the kernel is compiled anew and its entry overwritten."""
    cache_file = getattr(getattr(dispatcher, "_cache", None), "_cache_file", None)
    if cache_file is not None and hasattr(cache_file, "_source_stamp"):
        cache_file._source_stamp = (cache_file._source_stamp, FINGERPRINT)
    return dispatcher


def kernel(*, parallel: bool = False, name: str | None = None, **flags):
    """``njit(cache=True, **flags)``, parallel if ``parallel`` and the process has threads.

    ``name``: the kernel's name (a factory-made function needs one of its own, so a cache index
    of its own: ``cached_kernel``).  ``fastmath`` is refused (see the module docstring)."""
    if "fastmath" in flags:
        raise TypeError("jit.kernel: fastmath is not allowed (reassociated sums compile to "
                        "host-dependent code and bits: see mpsflow.jit)")

    def decorate(py_func):
        if name is not None:
            py_func.__name__ = py_func.__qualname__ = name
        if PARALLEL:
            py_func.__qualname__ += "_parallel"
        return _stamp(njit(cache=True, parallel=parallel and PARALLEL, **flags)(py_func))

    return decorate


def cached_kernel(py_func, name, **flags):
    """``jit.kernel`` of a factory-made function, renamed ``name`` first.

    numba names a kernel's cache index file by qualname and line, so kernels made by one
    factory would share an index.  That is unsafe: two processes compiling on a cold cache
    (``snakemake -j2``) can each give a different kernel the same entry number, and the index
    then maps a kernel to another's machine code (the viscous sub-steps of one row width would
    run another width's code, and crash).  A name of its own gives each kernel an index
    of its own (``tests/test_jit.py::test_every_cached_kernel_has_a_cache_index_of_its_own``).
    """
    return kernel(name=name, **flags)(py_func)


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


@intrinsic
def madd_pair(typingctx, su, sv, a, arr, c):
    """``(su + a * arr[c], sv + a * arr[c + 1])`` as one two-lane multiply and one two-lane add
    on the pair ``arr[c:c + 2]`` (one 16-byte load).  Each lane does the same IEEE operations
    as the scalar form, so the result is the same to the last bit; numba leaves LLVM's
    superword vectoriser off (numba issue #8705), so the scalar form costs two loads, two
    multiplies and two adds.  For a row sum over interleaved (u, v) pairs (the viscous
    sub-steps): 4 instructions per entry instead of 9.  ``c`` is unsigned (``uint64``), and,
    as in numba's own indexing, nothing checks it against the array's bounds."""
    if not (isinstance(arr, types.Array) and arr.dtype == types.float64 and arr.ndim == 1
            and isinstance(c, types.Integer) and not c.signed):
        return None
    sig = types.UniTuple(types.float64, 2)(types.float64, types.float64, types.float64, arr, c)

    def codegen(context, builder, signature, args):
        vsu, vsv, va, varr, vc = args
        data = context.make_array(signature.args[3])(context, builder, varr).data
        pair_t = ir.VectorType(ir.DoubleType(), 2)
        pair = builder.load(builder.bitcast(builder.gep(data, [vc]), pair_t.as_pointer()),
                            align=8)
        lane = [ir.Constant(ir.IntType(32), 0), ir.Constant(ir.IntType(32), 1)]
        undef = ir.Constant(pair_t, ir.Undefined)
        factor = builder.insert_element(builder.insert_element(undef, va, lane[0]), va, lane[1])
        acc = builder.insert_element(builder.insert_element(undef, vsu, lane[0]), vsv, lane[1])
        acc = builder.fadd(acc, builder.fmul(factor, pair))
        return context.make_tuple(builder, signature.return_type,
                                  [builder.extract_element(acc, lane[0]),
                                   builder.extract_element(acc, lane[1])])

    return sig, codegen


@intrinsic
def stack_buffer(typingctx, n):
    """A pointer to ``n`` float64 on the calling kernel's stack (``n`` a compile-time constant),
    for ``numba.carray(stack_buffer(n), shape)``: a small array of accumulators that never
    leaves the kernel.  The compiler knows stack memory does not alias the kernel's argument
    arrays, so it keeps accumulators indexed by unrolled constants in registers; in a heap array
    (``np.zeros``) each ``+=`` is a load and a store, since a store there might change the
    arguments the loop reads next.  The arithmetic is the same, so are the bits.  The
    buffer is uninitialised and lives until the kernel returns."""
    if not isinstance(n, types.IntegerLiteral) or n.literal_value < 1:
        return None
    size = n.literal_value

    def codegen(context, builder, signature, args):
        buf = cgutils.alloca_once(builder, ir.ArrayType(ir.DoubleType(), size))
        return builder.bitcast(buf, ir.DoubleType().as_pointer())

    return types.CPointer(types.float64)(n), codegen
