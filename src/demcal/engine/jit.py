"""The numba flags in one place: cached, reproducible compilation, and the cache keyed to
the engine's sources."""

import functools
import hashlib
import os
import re
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numba
from numba.core import caching, cpu, event, options
from numba.core.compiler import Flags

# The parallel layer: OpenMP starts a parallel loop in ~4 us on the project machine, numba's
# workqueue in ~100 us and TBB in ~360 us (measured), which would cost more than a step of a
# 10,000-sphere bed. A user's NUMBA_THREADING_LAYER still wins.
if "NUMBA_THREADING_LAYER" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

# cache=True: a second process loads the compiled kernels instead of compiling again.
# fastmath=False: the same inputs give the same bits on the same machine. Not even FMA
# contraction: it was 7 % faster on the dense box, but a process that compiled the kernels
# and one that loaded them from the cache then gave different bits (and different repose
# piles) for the same run.
# error_model="numpy": a float division by zero gives inf or nan (which the step loop
# reports as a non-finite value) instead of a test and a branch per division, which would
# keep loops from being vectorised.
JIT_FLAGS = {"cache": True, "fastmath": False, "nogil": True, "error_model": "numpy"}

# numba has the ``noalias`` compiler flag (its parallel loops use it) but no jit option for
# it: registered here. On a kernel whose array arguments never share memory, it lets LLVM
# vectorise loops that read arrays by index (gathers) and write others, which it must
# otherwise assume may overlap. Without the flag (a numba that renamed it) the same code
# runs, scalar.
if not hasattr(cpu.CPUTargetOptions, "noalias") and "noalias" in Flags.options:
    cpu.CPUTargetOptions.noalias = options._mapping("noalias")
NOALIAS = {"noalias": True} if hasattr(cpu.CPUTargetOptions, "noalias") else {}

# numba counts references to arrays with atomic increments and decrements: for each array
# of a tuple argument of an inlined function, each view made, at every call. A kernel that
# allocates nothing and only borrows its caller's arrays can go without (numba's ``_nrt``
# option, as its own tests use it): the chunk kernels of the step, whose counts were ~10 %
# of a step on a small bed (~1,400 per step), and which two threads fought over. numba
# refuses to compile an allocation in such a kernel (or a parallel loop: those allocate). A
# numba without the option counts, with the same results.
NO_REFCOUNT = {"_nrt": False} if hasattr(cpu.CPUTargetOptions, "_nrt") else {}

# A kernel only other kernels call needs neither the wrapper that lets Python call it nor
# the C one: numba builds both for every function it compiles, ~10 % of a cold compile.
INNER = ({"no_cpython_wrapper": True, "no_cfunc_wrapper": True}
         if hasattr(cpu.CPUTargetOptions, "no_cfunc_wrapper") else {})


ENGINE_DIR = Path(__file__).resolve().parent


def kernel_sources() -> list[Path]:
    """The engine files compiled code can depend on: those that compile (they use ``njit``
    or ``intrinsic``) and the engine modules they import, whose constants and functions
    compiled code freezes or inlines (``layout``, ``vec``, ...)."""
    texts = {p.stem: p.read_text(encoding="utf-8") for p in ENGINE_DIR.glob("*.py")}
    todo = [name for name, text in texts.items() if re.search(r"\b(njit|intrinsic)\b", text)]
    found: set[str] = set()
    while todo:
        name = todo.pop()
        if name in found or name not in texts:
            continue
        found.add(name)
        todo += re.findall(r"^from demcal\.engine\.(\w+) import", texts[name], flags=re.M)
        todo += re.findall(r"^from demcal\.engine import (\w+)", texts[name], flags=re.M)
    return sorted(ENGINE_DIR / f"{name}.py" for name in found)


def _engine_digest() -> str:
    """SHA-256 (16 hex digits) of the names and bytes of ``kernel_sources()``."""
    h = hashlib.sha256()
    for path in kernel_sources():
        h.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    return h.hexdigest()[:16]


ENGINE_DIGEST = _engine_digest()


class EngineCacheLocator(caching._SourceFileBackedLocatorMixin, caching._CacheLocator):
    """numba's cache for the engine's kernels, in a folder named by ``ENGINE_DIGEST``.

    numba keys a cached function to its own file only, but a kernel inlines functions and
    freezes constants of the engine's other files: an edit of ``layout.py`` would leave the
    kernels of ``steps.py`` loading stale machine code. Here an edit of any of the
    ``kernel_sources()`` gives every kernel a new folder. The folder lies in
    ``NUMBA_CACHE_DIR`` when the user sets it, else in the engine's ``__pycache__`` or, if
    that is read-only, the user's cache folder."""

    def __init__(self, py_func, py_file, root):
        self._py_file = py_file
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = os.path.join(root, f"demcal-engine-{ENGINE_DIGEST}")

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return ENGINE_DIGEST

    @classmethod
    def from_function(cls, py_func, py_file):
        if Path(py_file).resolve().parent != ENGINE_DIR:
            return None
        root = _cache_root()
        return None if root is None else cls(py_func, py_file, str(root))


@functools.cache
def _cache_root() -> Path | None:
    """The first of ``NUMBA_CACHE_DIR`` (if set), the engine's ``__pycache__`` and the
    user's cache folder where the engine's cache folder can be made (None: nowhere)."""
    roots = ([numba.config.CACHE_DIR] if numba.config.CACHE_DIR else
             [str(ENGINE_DIR / "__pycache__"),
              caching.AppDirs(appname="demcal", appauthor=False).user_cache_dir])
    for root in roots:
        folder = Path(root) / f"demcal-engine-{ENGINE_DIGEST}"
        try:
            folder.mkdir(parents=True, exist_ok=True)
            tempfile.TemporaryFile(dir=folder).close()  # writable, as numba checks it
        except OSError:
            continue
        return Path(root)
    return None


_LOCATORS = getattr(caching, "CacheImpl", getattr(caching, "_CacheImpl", None))._locator_classes
if EngineCacheLocator not in _LOCATORS:
    _LOCATORS.insert(0, EngineCacheLocator)


def njit(*args, **kwargs):
    """``numba.njit`` with demcal's flags (explicit keyword arguments win)."""
    flags = {**JIT_FLAGS, **kwargs}
    if args and callable(args[0]):
        return numba.njit(**flags)(args[0])
    return numba.njit(*args, **flags)


def cache_folder() -> Path | None:
    """Where the engine's compiled kernels are cached (``EngineCacheLocator``; None: no
    folder is writable, and every process compiles them)."""
    root = _cache_root()
    return None if root is None else root / f"demcal-engine-{ENGINE_DIGEST}"


class CompileClock(event.Listener):
    """numba's compiling in this process: ``seconds`` so far (of the outermost
    ``numba:compile`` events: a kernel's compile includes those of the kernels it calls),
    ``kernels``, the specialisations compiled, and ``heralds``, called with True when a
    compile begins and False when it ends (a kernel loaded from the cache is no compile)."""

    def __init__(self):
        self.seconds = 0.0
        self.kernels = 0
        self.heralds: list[Callable[[bool], None]] = []
        self._depth = 0
        self._t0 = 0.0

    def on_start(self, event):
        if self._depth == 0:
            self._t0 = time.perf_counter()
            for herald in list(self.heralds):
                herald(True)
        self._depth += 1

    def on_end(self, event):
        self._depth -= 1
        self.kernels += 1
        if self._depth == 0:
            self.seconds += time.perf_counter() - self._t0
            for herald in list(self.heralds):
                herald(False)


COMPILE = CompileClock()
event.register("numba:compile", COMPILE)
