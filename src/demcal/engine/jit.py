"""The numba flags in one place: cached, reproducible compilation."""

import os

import numba
from numba.core import cpu, options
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


def njit(*args, **kwargs):
    """``numba.njit`` with demcal's flags (explicit keyword arguments win)."""
    flags = {**JIT_FLAGS, **kwargs}
    if args and callable(args[0]):
        return numba.njit(**flags)(args[0])
    return numba.njit(*args, **flags)
