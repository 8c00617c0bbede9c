"""A team of threads that stays in one parallel region over many steps: atomics, a joining
handshake and a spinning barrier for numba kernels.

numba starts a parallel loop in ~3-4 us on the project machine (OpenMP), twice per step: on a
bed of 1,000 spheres, whose step takes ~80 us on two threads, that is a tenth of it. A
``prange`` over the team's members (one iteration per thread) whose bodies meet at a barrier
(~0.3 us) instead of leaving the region costs less. numba has no atomics on the CPU: these
are LLVM's, as numba's own CUDA target emits them.

A barrier among iterations that the threading layer runs one after another would never
open, so the members first ``join`` with a timeout: if one does not arrive in time, the
team is called off (everyone sees it), and the caller takes its usual path.
"""

from __future__ import annotations

import platform

from llvmlite import ir
from numba import types
from numba.core import cgutils
from numba.extending import intrinsic

from demcal.engine.jit import njit

# the sync array: int64, its counters a cache line (8 int64) apart, so a spinning member's
# reads do not slow down the others' writes to the next counter
JOIN, COUNT, GENERATION = 0, 8, 16
SYNC_SIZE = 24
CALLED_OFF = 1 << 40  # added to JOIN by a member that waited in vain
JOIN_TIMEOUT_CYCLES = 1 << 28  # ~0.1 s at 2.5 GHz; a member's wake-up takes microseconds

_X86 = platform.machine().lower() in ("x86_64", "amd64", "i386", "i686")


def _pointer(context, builder, sig, args):
    ary = context.make_array(sig.args[0])(context, builder, args[0])
    return cgutils.get_item_pointer(context, builder, sig.args[0], ary, [args[1]])


@intrinsic
def atomic_add(typingctx, arr, i, value):
    """``arr[i] += value`` atomically (sequentially consistent); returns the old value."""
    sig = types.int64(arr, i, types.int64)

    def codegen(context, builder, sig, args):
        return builder.atomic_rmw("add", _pointer(context, builder, sig, args), args[2],
                                  "seq_cst")
    return sig, codegen


@intrinsic
def atomic_load(typingctx, arr, i):
    """``arr[i]``, read atomically (sequentially consistent)."""
    sig = types.int64(arr, i)

    def codegen(context, builder, sig, args):
        return builder.load_atomic(_pointer(context, builder, sig, args), "seq_cst", 8)
    return sig, codegen


@intrinsic
def atomic_store(typingctx, arr, i, value):
    """``arr[i] = value`` atomically (sequentially consistent)."""
    sig = types.void(arr, i, types.int64)

    def codegen(context, builder, sig, args):
        builder.store_atomic(args[2], _pointer(context, builder, sig, args), "seq_cst", 8)
        return context.get_dummy_value()
    return sig, codegen


@intrinsic
def compare_and_swap(typingctx, arr, i, expected, value):
    """If ``arr[i] == expected``, set it to ``value``, atomically; returns whether it did."""
    sig = types.boolean(arr, i, types.int64, types.int64)

    def codegen(context, builder, sig, args):
        pair = builder.cmpxchg(_pointer(context, builder, sig, args), args[2], args[3],
                               "seq_cst", "seq_cst")
        return builder.extract_value(pair, 1)
    return sig, codegen


@intrinsic
def cycles(typingctx):
    """The processor's cycle counter (LLVM's ``readcyclecounter``), for timeouts only."""
    sig = types.int64()

    def codegen(context, builder, sig, args):
        fn = cgutils.get_or_insert_function(builder.module, ir.FunctionType(ir.IntType(64), []),
                                            "llvm.readcyclecounter")
        return builder.call(fn, [])
    return sig, codegen


@intrinsic
def spin_pause(typingctx):
    """A spin-wait hint (x86 ``pause``: lets the other hyperthread run, saves power)."""
    sig = types.void()

    def codegen(context, builder, sig, args):
        if _X86:
            fn = cgutils.get_or_insert_function(builder.module,
                                                ir.FunctionType(ir.VoidType(), []),
                                                "llvm.x86.sse2.pause")
            builder.call(fn, [])
        return context.get_dummy_value()
    return sig, codegen


@njit(inline="always")
def join(sync, size):
    """Whether all ``size`` members arrived (each calls this once; ``sync`` zero before the
    region). A member that waits ``JOIN_TIMEOUT_CYCLES`` in vain calls the team off, unless
    the last one arrives at that moment: all members then return False, late ones too."""
    if atomic_add(sync, JOIN, 1) + 1 > size:  # called off before this one came
        return False
    start = cycles()
    while True:
        seen = atomic_load(sync, JOIN)
        if seen == size:
            return True
        if seen > size:
            return False
        if cycles() - start > JOIN_TIMEOUT_CYCLES and compare_and_swap(
                sync, JOIN, seen, seen + CALLED_OFF):
            return False
        spin_pause()


@njit(inline="always")
def barrier(sync, size):
    """Wait until all ``size`` members of a joined team have arrived here: the last to come
    resets the count and opens the barrier by moving the generation on; everything each
    member wrote before it is then seen by all."""
    generation = atomic_load(sync, GENERATION)
    if atomic_add(sync, COUNT, 1) == size - 1:
        atomic_store(sync, COUNT, 0)
        atomic_add(sync, GENERATION, 1)
        return
    while atomic_load(sync, GENERATION) == generation:
        spin_pause()
