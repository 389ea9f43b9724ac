"""The compiled (numba) kernels: how they split a frame's pixels over threads (``prange``), and
the record of what a process compiled (`compile_log`), so no timing includes a compilation."""

from __future__ import annotations

import time

from llvmlite import ir
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

__all__ = ["CHUNK", "KERNEL", "PREFETCH_AHEAD", "n_chunks", "prefetch", "float_bits", "bits_float", "CompileLog", "compile_log",
           "PackageCacheLocator", "install_cache_locator"]

class PackageCacheLocator:
    """Where numba caches the package's compiled kernels, keyed by content, not by time stamps.

    numba's own locators key a cache by the source file's path and modification time, and check
    only the file that defines a kernel: a kernel that inlined a function from another module
    keeps its old machine code after that module is edited, and a second checkout (a fresh clone
    in CI) compiles everything again. This locator names the cache folder by the module's place in
    the package and the digest of its kernel closure (`aliasing.sources.kernel_digest`), and
    uses that digest as the freshness stamp: an edit anywhere in the closure compiles anew, an
    identical checkout anywhere reuses the cache. The folder is under ``NUMBA_CACHE_DIR`` when set,
    else the module's ``__pycache__``; a loaded plug-in's folder is keyed the same way, a file
    elsewhere is left to numba's locators.
    """

    def __init__(self, py_func, py_file, digest: str, folder: str):
        self._lineno = py_func.__code__.co_firstlineno
        self._digest = digest
        self._path = folder

    def ensure_cache_path(self):
        import os
        import tempfile

        os.makedirs(self._path, exist_ok=True)
        tempfile.TemporaryFile(dir=self._path).close()

    def get_cache_path(self):
        return self._path

    def get_source_stamp(self):
        return self._digest

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        import os
        from pathlib import Path

        from numba.core import config

        from aliasing.sources import PACKAGE_DIR, kernel_digest

        digest = kernel_digest(py_file)
        if digest is None:
            return None
        path = Path(py_file).resolve()
        try:
            name = "aliasing-" + "-".join(path.relative_to(PACKAGE_DIR).with_suffix("").parts)
        except ValueError:  # a plug-in's kernel (its folder is a code root)
            name = "plugin-" + path.stem
        name += "-" + digest[:16]
        base = config.CACHE_DIR or os.path.join(os.path.dirname(os.path.abspath(py_file)), "__pycache__")
        self = cls(py_func, py_file, digest, os.path.join(base, name))
        try:
            self.ensure_cache_path()
        except OSError:  # not writable: numba's own locators choose (a user-wide folder)
            return None
        return self


def install_cache_locator() -> None:
    """Make `PackageCacheLocator` numba's first choice for the package's kernels (before any is
    defined; `aliasing/__init__.py` calls it). numba keeps its locators in a class attribute; if
    a numba version moves it, its own locators stay in use."""
    try:
        from numba.core.caching import CacheImpl, _CacheLocator
    except ImportError:  # pragma: no cover - another numba layout: its own locators
        return
    _CacheLocator.register(PackageCacheLocator)
    if PackageCacheLocator not in CacheImpl._locator_classes:
        CacheImpl._locator_classes.insert(0, PackageCacheLocator)


install_cache_locator()  # before this module's own kernels


#: Pixels per task of the parallel drivers. Each heavy kernel is a serial loop over a range of
#: pixels (``_*_rows``, its helpers inlined there) and a parallel driver over ranges of CHUNK:
#: numba's parfor passes on a large inlined loop body are what made the first run slow (EWA's
#: kernel alone took 87 s to compile with the body in the parallel loop, 5 s now), while inlining
#: into a serial loop keeps the hot path as fast as before (benchmarks/bench_first_run.py).
CHUNK = 1024

# SIMD. LLVM turns a kernel's inner loop into vector code only when nothing in it branches per
# element. Two things numba adds by default stop it: (1) with the default error model every
# floating-point division tests its divisor and raises ZeroDivisionError, a branch per division;
# ``error_model="numpy"`` drops the test (IEEE division: the same quotient for every nonzero
# divisor, inf or nan instead of the exception), so the hot kernels use it where each divisor is
# nonzero by construction (the rasterizer: non-degenerate triangles, depths past the near plane;
# the lookups: input that could make one zero, uv beyond 2^51 texels, is refused at the edge);
# (2) a signed array index gets a wrap-around for negative values, which turns consecutive
# addresses into a gather; unsigned (``np.uint64``) indices into a flat view do not. With both the
# rasterizer's span loop went from scalar to AVX2 code (benchmarks/bench_spine.py, README), and
# the filters' lookups, whose pixel, texel and channel indices are all unsigned, shade 1.4-2.3x faster
# (a gather of texels does not vectorise, but every signed index costs a compare and a select).
#: The flags of the hot kernels: ``@njit(**KERNEL)`` or ``@njit(parallel=True, **KERNEL)``.
KERNEL = dict(cache=True, error_model="numpy")


#: How many lookups ahead a loop over a list of uv (the public ``sample``) asks for its texels:
#: random lookups into a texture that is not in cache wait on memory, one lookup at a time unless
#: the next ones' texels are already on their way. 8 and 16 ahead were 1.4-2.7x faster than none
#: (1M random bilinear lookups in a 1024^2 RGB texture, the 2-core machine); more was slower.
PREFETCH_AHEAD = 8


@intrinsic
def prefetch(typingctx, array, index):
    """Ask the memory system for the cache line of ``array[index]`` (a 1-D array, an integer
    index) without waiting for it: LLVM's ``llvm.prefetch`` (read, keep in all cache
    levels), an x86 ``prefetcht0``. It never faults, so an index past the end is harmless; it
    changes no value, only when the later load finds its data."""
    if not (isinstance(array, types.Array) and array.ndim == 1 and isinstance(index, types.Integer)):
        return None

    def codegen(context, builder, signature, args):
        ary = context.make_array(signature.args[0])(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [args[1]])
        i8p = ir.IntType(8).as_pointer()
        i32 = ir.IntType(32)
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.VoidType(), [i8p, i32, i32, i32]), "llvm.prefetch.p0i8")
        # rw = 0 (read), locality = 3 (keep in every level), cache type = 1 (data)
        builder.call(fn, [builder.bitcast(ptr, i8p), ir.Constant(i32, 0), ir.Constant(i32, 3), ir.Constant(i32, 1)])
        return context.get_dummy_value()

    return types.void(array, index), codegen


@intrinsic
def float_bits(typingctx, x):
    """The IEEE 754 bits of a float64 as an int64 (a bit cast, no instruction: the bits stay in
    the register, so a loop using it can still become vector code)."""
    if not (isinstance(x, types.Float) and x.bitwidth == 64):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.IntType(64))

    return types.int64(x), codegen


@intrinsic
def bits_float(typingctx, i):
    """The float64 whose IEEE 754 bits are the int64 ``i`` (`float_bits` undone)."""
    if not (isinstance(i, types.Integer) and i.bitwidth == 64):
        return None

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], ir.DoubleType())

    return types.float64(i), codegen


@njit(cache=True)
def n_chunks(n: int) -> int:
    """How many CHUNK-sized ranges cover n pixels (the parallel drivers' trip count)."""
    return (n + CHUNK - 1) // CHUNK


class CompileLog:
    """Which numba functions this process compiled (cache misses only: loads from the cache are
    not compiles), and the time spent compiling them."""

    def __init__(self):
        self.compiled: list[str] = []
        self.seconds = 0.0
        self._open: list[float] = []

    def names(self) -> list[str]:
        return list(self.compiled)


_LOG: CompileLog | None = None


def compile_log() -> CompileLog:
    """The process's compile log, listening to numba's ``numba:compile`` events from the first call."""
    global _LOG
    if _LOG is None:
        from numba.core import event

        log = CompileLog()

        class _Listener(event.Listener):
            def on_start(self, ev):
                log._open.append(time.perf_counter())

            def on_end(self, ev):
                t0 = log._open.pop()
                if not log._open:  # count nested compiles (callees) once, in the outermost
                    log.seconds += time.perf_counter() - t0
                d = ev.data["dispatcher"]
                log.compiled.append(f"{d.py_func.__module__}.{d.py_func.__qualname__}{tuple(str(a) for a in ev.data['args'])}")

        event.register("numba:compile", _Listener())
        _LOG = log
    return _LOG
